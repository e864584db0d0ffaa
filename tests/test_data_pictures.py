"""Pictures of datasets and the `python -m benchbench.data` command line."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from benchbench.core.contracts import Sample, SampleMeta
from benchbench.data.__main__ import main
from benchbench.data.labelme import write_sample
from benchbench.core.keypoints import POINT_COLOURS
from benchbench.data.pictures import contact_sheet, marked_copy


def test_points_are_drawn_around_their_pixel() -> None:
    image = np.zeros((64, 64, 3), np.uint8)
    points = np.array([[20.0, 30.0], [40.0, 10.0], [50.0, 50.0]], np.float32)
    drawn = marked_copy(image, points, radius=4)
    for (x, y), colour in zip(points.astype(int), POINT_COLOURS):
        ring = drawn[y - 4, x]  # straight above the centre, on the ring
        assert np.argmax(ring) == int(np.argmax(colour)) and ring.max() > 100
        assert not drawn[y, x].any()  # the centre itself stays visible
    doubled = marked_copy(image, points, scale=2.0, radius=4)
    # scaled twice, P_w's centre (20, 30) moves to (40.5, 60.5): its ring passes 4 px above
    assert doubled.shape == (128, 128, 3) and doubled[56:58, 39:43, 0].max() > 100 and not doubled[60:62, 40:42].any()


def test_contact_sheet_lays_out_crops_and_frames() -> None:
    meta = SampleMeta(source="x", mm_per_px=0.8, roi_box=(100, 100, 256, 256))
    crops = [Sample(np.full((256, 256, 3), 90, np.uint8), np.full((3, 2), 100, np.float32), meta) for _ in range(10)]
    frames = [Sample(np.full((1080, 1920, 3), 50, np.uint8), np.full((3, 2), 200, np.float32), meta) for _ in range(2)]
    sheet = contact_sheet(crops, frames, columns=4, frame_scale=0.25)
    assert sheet.shape[1] == 4 * 256 + 3 * 2
    assert sheet.shape[0] == 3 * 256 + 2 * 2 + 6 + 270


def test_sheet_command_on_a_labelme_folder(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    for k in range(3):
        image = rng.integers(0, 256, (256, 256, 3), dtype=np.uint8)
        write_sample(tmp_path / "data", "train", f"s{k}", image, np.array([[90, 120], [120, 121], [190, 122]]))
    out = tmp_path / "sheet.png"
    assert main(["sheet", "--root", str(tmp_path / "data"), "--frames", "0", "--out", str(out)]) == 0
    sheet = cv2.imread(str(out))
    assert sheet is not None and sheet.shape[1] == 8 * 256 + 7 * 2


def test_help_works_for_every_command(capsys: pytest.CaptureFixture) -> None:
    for command in ("generate", "sheet", "clip"):
        with pytest.raises(SystemExit) as done:
            main([command, "--help"])
        assert done.value.code == 0
    assert "--n-scenes" in capsys.readouterr().out


def test_clip_command_writes_a_readable_video(tmp_path: Path) -> None:
    out = tmp_path / "clip.mp4"
    assert main(["clip", "--sequence", "Italy_switch", "--frames", "3", "--cache-dir", str(tmp_path), "--out", str(out)]) == 0
    capture = cv2.VideoCapture(str(out))
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == 3 and int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)) == 512
