"""The corruption grid command: a PNG of corruptions × severities on one crop."""

from __future__ import annotations

import cv2
import numpy as np

from benchbench.plots.corruptions import main
from benchbench.plots.corruptions_grid import render_grid
from benchbench.plots.scene_sketch import sketch_wheel_rail


def test_grid_has_one_tile_per_corruption_and_severity():
    image, keypoints = sketch_wheel_rail(128, seed=0)
    picture = render_grid(image, keypoints, ["fog", "hflip", "gaussian_noise"], (1, 5), seed=0, cell=64, groups=1)
    gap = 2
    assert picture.shape[1] == 2 * 64 + gap
    assert picture.shape[0] == 64 + 4 * gap + 3 * 64 + 2 * gap
    fog_1 = picture[64 + 4 * gap : 64 + 4 * gap + 64, :64].astype(int)
    fog_5 = picture[64 + 4 * gap : 64 + 4 * gap + 64, 64 + gap :].astype(int)
    assert fog_5[20:].mean() > fog_1[20:].mean()


def test_grid_command_writes_a_png_from_an_image_file(tmp_path):
    source = tmp_path / "crop.png"
    image, _ = sketch_wheel_rail(128, seed=1)
    cv2.imwrite(str(source), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    out = tmp_path / "grid.png"
    assert main(["grid", "--image", str(source), "--out", str(out), "--names", "snow", "rotation", "--cell", "64", "--groups", "1"]) == 0
    written = cv2.imread(str(out))
    assert written is not None and written.shape[1] == 3 * 64 + 2 * 2
    assert np.unique(written.reshape(-1, 3), axis=0).shape[0] > 50
