"""Hand-drawn test images: three vertical brightness steps where P_w, P_r1, P_r2 sit."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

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


def write_labelme_folder(root: Path) -> Path:
    """A LabelMe folder built by hand under root: 6 test and 4 train images with three point shapes each."""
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
