"""Fixtures shared by the core tests: a hand-built LabelMe folder and a venv with the example plugin."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
from pathlib import Path

import cv2
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLE_PLUGIN = REPO / "examples" / "benchbench-example-plugin"

EDGE_XS = (70, 120, 180)
"""Columns where the hand-drawn images step in brightness: x of P_w, P_r1, P_r2 are these − 0.5."""


def edge_image(shift: int = 0) -> np.ndarray:
    """A 256×256 RGB image with three vertical brightness steps (a wheel edge and a rail head)."""
    image = np.full((256, 256, 3), 40, np.uint8)
    a, b, c = (x + shift for x in EDGE_XS)
    image[:, a:b] = 110  # wheel flange face
    image[:, b:c] = 220  # rail head
    image[:, c:] = 60    # field side, close to the left so that a roll adds no strong edge
    return image


@pytest.fixture(scope="session")
def labelme_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A LabelMe folder built by hand: 6 test and 4 train images with three point shapes each."""
    root = tmp_path_factory.mktemp("labelme")
    for split, count in (("test", 6), ("train", 4)):
        images, labels = root / "images" / f"{split}256", root / "labels" / f"{split}256"
        images.mkdir(parents=True)
        labels.mkdir(parents=True)
        for k in range(count):
            shift = 3 * k - 6
            cv2.imwrite(str(images / f"img_{k:03d}.png"), cv2.cvtColor(edge_image(shift), cv2.COLOR_RGB2BGR))
            shapes = [
                {"label": name, "points": [[x + shift - 0.5, 160.0]], "group_id": None, "shape_type": "point", "flags": {}}
                for name, x in zip(("P_w", "P_r1", "P_r2"), EDGE_XS)
            ]
            doc = {"version": "5.2.1", "flags": {}, "shapes": shapes, "imagePath": f"../../images/{split}256/img_{k:03d}.png",
                   "imageData": None, "imageHeight": 256, "imageWidth": 256}
            (labels / f"img_{k:03d}.json").write_text(json.dumps(doc))
    return root


def make_venv(env_dir: Path, *packages: Path) -> Path:
    """A fresh venv seeing this environment's packages, with the given package folders pip-installed."""
    venv.EnvBuilder(system_site_packages=True, with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    # pip's --python installs into the venv with this environment's pip and setuptools.
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-deps",
         "--no-build-isolation", *map(str, packages)],
        check=True,
    )
    return python


@pytest.fixture(scope="session")
def plugin_python(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The python of a fresh venv with the example plugin package pip-installed."""
    return make_venv(tmp_path_factory.mktemp("venv"), EXAMPLE_PLUGIN)


def run_benchbench(python: Path, *args: str, cwd: Path, module: str = "benchbench") -> subprocess.CompletedProcess:
    """Run `python -m <module> args` in cwd, capturing its output."""
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([str(python), "-m", module, *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=600)
