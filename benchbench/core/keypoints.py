"""The conventions every stage shares: point order, pixel centres, heatmap cells, displacement.

Images are H×W×3 uint8 RGB. Keypoints are float32 arrays of shape (3, 2), rows in the order
P_w, P_r1, P_r2, columns (x, y) in pixels of the image they belong to. Pixel (row i, column j)
has its centre at (x=j, y=i).
"""

from __future__ import annotations

import numpy as np

POINT_NAMES: tuple[str, str, str] = ("P_w", "P_r1", "P_r2")
"""Wheel flange point; gauge-side rail head edge (EN 13848-1 point P); field-side rail head edge."""

CROP_SIZE = 256
"""Side of the square RoI the detectors see, in pixels."""

HEATMAP_STRIDE = 4
"""Input pixels per heatmap cell (256×256 input, 64×64 heatmaps)."""
POINT_COLOURS: tuple[tuple[int, int, int], ...] = ((255, 60, 60), (60, 255, 60), (80, 140, 255))
"""RGB of P_w, P_r1, P_r2 in every picture."""


def as_keypoints(points: object) -> np.ndarray:
    """Validate and convert anything array-like to a (3, 2) float32 keypoint array."""
    array = np.asarray(points, dtype=np.float32)
    if array.shape != (3, 2):
        raise ValueError(f"keypoints must have shape (3, 2) (P_w, P_r1, P_r2 × x, y), got {array.shape}")
    return array


def cell_to_pixel(cell: np.ndarray | float, stride: int = HEATMAP_STRIDE) -> np.ndarray | float:
    """Image pixel coordinate of the centre of heatmap cell index `cell` (either axis).

    A cell of stride s covers input pixels s·u … s·u + s − 1, whose centre is s·u + (s − 1)/2
    (1.5 for stride 4).
    """
    return stride * np.asarray(cell, dtype=np.float32) + (stride - 1) / 2.0


def pixel_to_cell(pixel: np.ndarray | float, stride: int = HEATMAP_STRIDE) -> np.ndarray | float:
    """Heatmap cell coordinate (fractional) of an image pixel coordinate; inverse of cell_to_pixel."""
    return (np.asarray(pixel, dtype=np.float32) - (stride - 1) / 2.0) / stride


def displacement_mm(keypoints: np.ndarray, mm_per_px: float) -> np.ndarray:
    """Lateral displacement D = (x_w − x_r1) · mm_per_px for one (3, 2) or many (N, 3, 2) keypoint sets."""
    points = np.asarray(keypoints, dtype=np.float64)
    return (points[..., 0, 0] - points[..., 1, 0]) * mm_per_px


def crop_offset(keypoints: np.ndarray, box_xy: tuple[float, float]) -> np.ndarray:
    """Keypoints of a full frame expressed in a crop whose top-left pixel is at `box_xy`."""
    return (as_keypoints(keypoints) - np.asarray(box_xy, dtype=np.float32)).astype(np.float32)
