"""RoI calibration metric (Sect. 4.2): do the ground-truth points fall inside the predicted box?

A point is inside a box (x, y, w, h) when it lies within the pixel centres the crop holds:
x ≤ px ≤ x + w − 1 and y ≤ py ≤ y + h − 1 (full-frame pixels, pixel-centre convention).
"""

from __future__ import annotations

import numpy as np


def points_inside(keypoints: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Per frame, whether all three points lie inside its box: (N, 3, 2) points, (N, 4) boxes -> (N,) bool."""
    points = np.asarray(keypoints, dtype=np.float64)
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if points.ndim != 3 or points.shape[1:] != (3, 2) or len(points) != len(boxes):
        raise ValueError(f"need (N, 3, 2) points and (N, 4) boxes, got {points.shape} and {boxes.shape}")
    lo = boxes[:, None, :2]
    hi = boxes[:, None, :2] + boxes[:, None, 2:] - 1
    inside = (points >= lo) & (points <= hi)
    return inside.all(axis=(1, 2))


def roi_hit_rate(keypoints: np.ndarray, boxes: np.ndarray) -> float:
    """Share of frames whose three ground-truth points all lie inside the predicted box (NaN: none)."""
    hits = points_inside(keypoints, boxes)
    return float(hits.mean()) if hits.size else float("nan")
