"""P_w, P_r1 and P_r2 drawn on an image: one marker each, at its place on the image scaled for display."""

from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np

from benchbench.core.keypoints import POINT_COLOURS

SUBPIXEL_BITS = 4
"""Fractional bits of the circles' centres and radii (OpenCV's `shift`): points fall between pixels."""


def scaled_points(points: np.ndarray, scale: float) -> np.ndarray:
    """Points of an image at their place on it scaled `scale` times, pixel centres kept (pixel j spans j ± 0.5)."""
    return (np.asarray(points, dtype=np.float64) + 0.5) * scale - 0.5


def draw_points(canvas: np.ndarray, points: np.ndarray | None, scale: float = 1.0,
                colours: Sequence[tuple[int, int, int]] = POINT_COLOURS, radii: Sequence[float] = (4, 4, 4),
                thickness: Sequence[int] = (1, 1, 1), cross: bool = False) -> np.ndarray:
    """Draw each finite point of an image on `canvas`, that image scaled `scale` times (in place; returned).

    Circles of `radii` (thickness -1: filled) at subpixel centres, or with `cross` crosses `radii` wide.
    """
    if points is None:
        return canvas
    for at, colour, radius, width in zip(scaled_points(points, scale), colours, radii, thickness):
        if not np.all(np.isfinite(at)):
            continue
        if cross:  # OpenCV's markers take whole pixels only
            cv2.drawMarker(canvas, (int(round(at[0])), int(round(at[1]))), colour, cv2.MARKER_CROSS, int(radius), width)
        else:
            one = 1 << SUBPIXEL_BITS
            centre = np.round(at * one).astype(int)
            cv2.circle(canvas, (int(centre[0]), int(centre[1])), int(round(radius * one)), colour, width, cv2.LINE_AA,
                       SUBPIXEL_BITS)
    return canvas
