"""Where the 256×256 RoI crops of a full frame go: several per scene, at different positions."""

from __future__ import annotations

import numpy as np

from benchbench.core.keypoints import CROP_SIZE

Box = tuple[int, int, int, int]


def centred_box(keypoints: np.ndarray, frame: tuple[int, int], size: int = CROP_SIZE) -> Box:
    """The RoI box (x, y, w, h) centred on the points' bounding box, kept inside the frame."""
    centre = (keypoints.min(axis=0) + keypoints.max(axis=0)) / 2.0
    x = int(np.clip(round(centre[0] - size / 2), 0, frame[0] - size))
    y = int(np.clip(round(centre[1] - size / 2), 0, frame[1] - size))
    return (x, y, size, size)


def crop_boxes(keypoints: np.ndarray, count: int, rng: np.random.Generator, frame: tuple[int, int],
               size: int = CROP_SIZE, margin: float = 12.0) -> list[Box]:
    """`count` boxes holding all points at least `margin` px inside, spread over the allowed range.

    The allowed range of the top-left corner is cut into `count` strata in x and in y, which are
    paired at random, so the points fall at clearly different places in the crops of one scene.
    """
    lo = np.maximum(keypoints.max(axis=0) + margin - (size - 1), 0.0)
    hi = np.minimum(keypoints.min(axis=0) - margin, np.asarray(frame, dtype=np.float64) - size)
    lo = np.minimum(lo, hi)
    strata = (np.arange(count)[:, None] + rng.uniform(0, 1, (count, 2))) / count
    strata[:, 1] = strata[rng.permutation(count), 1]
    corners = np.floor(lo + strata * (hi - lo)).astype(int)
    return [(int(x), int(y), size, size) for x, y in corners]
