"""Smooth fields over a window of the frame (light, fog): sampled on the full frame's coarse grid, upsampled."""

from __future__ import annotations

import cv2
import numpy as np

from benchbench.data.synthetic.raster import Window

FIELD_STEP = 8
"""Pixels per sample of the smooth fields (light, fog) before they are upsampled."""


def grid(window: Window) -> tuple[np.ndarray, np.ndarray]:
    """Full-frame pixel coordinates (x, y) of a coarse grid over the window.

    The grid is the full frame's own (sample k at k·step + (step − 1)/2), so a window's smooth
    fields are the full frame's, wherever the window lies.
    """
    x, y, w, h = window
    kx, ky = x // FIELD_STEP - 1, y // FIELD_STEP - 1
    gw, gh = (x + w) // FIELD_STEP - kx + 2, (y + h) // FIELD_STEP - ky + 2
    xs = (kx + np.arange(gw)) * FIELD_STEP + (FIELD_STEP - 1) / 2
    ys = (ky + np.arange(gh)) * FIELD_STEP + (FIELD_STEP - 1) / 2
    return np.meshgrid(xs, ys)


def upsample(field: np.ndarray, window: Window) -> np.ndarray:
    """A coarse field from grid at the window's full resolution (same dtype and channels)."""
    # window pixel u is full-frame x + u, which is grid sample (x + u − (step − 1)/2)/step − kx
    x, y = window[0], window[1]
    ox = (x - (FIELD_STEP - 1) / 2) / FIELD_STEP - (x // FIELD_STEP - 1)
    oy = (y - (FIELD_STEP - 1) / 2) / FIELD_STEP - (y // FIELD_STEP - 1)
    m = np.array([[1.0 / FIELD_STEP, 0, ox], [0, 1.0 / FIELD_STEP, oy]], dtype=np.float64)
    if field.dtype == np.float64:
        field = field.astype(np.float32)
    return cv2.warpAffine(field, m, (window[2], window[3]), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_REPLICATE)


def blend_band(canvas: np.ndarray, weight: np.ndarray, colour: tuple[int, int, int], window: Window) -> None:
    """Blend the canvas towards a colour by a coarse weight field (0..1), only where it is not 0."""
    rows = np.flatnonzero(weight.max(axis=1) > 0.0)
    if len(rows) == 0:
        return
    # below grid row rows[-1] + 1 the interpolated weight is 0: stop at that row's pixel
    first_zero = (window[1] // FIELD_STEP - 1 + int(rows[-1]) + 1) * FIELD_STEP + FIELD_STEP - window[1]
    last = int(np.clip(first_zero, 1, window[3]))
    band = upsample(weight, (window[0], window[1], window[2], last))
    w64 = np.round(band * 64.0).astype(np.uint8)
    w64 = cv2.merge([w64, w64, w64])
    kept = cv2.multiply(canvas[:last], cv2.subtract((64.0, 64.0, 64.0, 0.0), w64), scale=1 / 64.0)
    far = cv2.multiply(w64, (float(colour[0]), float(colour[1]), float(colour[2]), 0.0), scale=1 / 64.0)
    canvas[:last] = cv2.add(kept, far)
