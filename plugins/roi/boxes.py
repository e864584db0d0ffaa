"""Crop boxes shared by the RoI locators: a square of the detector's size centred on a point, kept in the frame."""

from __future__ import annotations

import numpy as np

from benchbench.core.contracts import Box, Sample


def centred_box(cx: float, cy: float, frame_wh: tuple[int, int], size: int) -> Box:
    """The size×size box whose centre is nearest to (cx, cy) and that lies inside the frame."""
    width, height = int(frame_wh[0]), int(frame_wh[1])
    if width < size or height < size:
        raise ValueError(f"a {size}×{size} RoI does not fit a {width}×{height} frame")
    # A crop of pixels x0 … x0 + size − 1 has its centre at x0 + (size − 1) / 2.
    x0 = int(np.clip(round(cx - (size - 1) / 2), 0, width - size))
    y0 = int(np.clip(round(cy - (size - 1) / 2), 0, height - size))
    return (x0, y0, size, size)


def frame_wh(sample: Sample) -> tuple[int, int]:
    """(width, height) of a sample's image."""
    height, width = sample.image.shape[:2]
    return width, height


def keypoint_centre(keypoints: np.ndarray) -> tuple[float, float]:
    """Centre of the bounding box of a set of (…, 3, 2) keypoints, NaN ignored."""
    points = np.asarray(keypoints, dtype=np.float64).reshape(-1, 2)
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    return float((lo[0] + hi[0]) / 2), float((lo[1] + hi[1]) / 2)
