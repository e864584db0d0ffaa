"""Compositing a layer of one colour over an image with a per-pixel opacity."""

from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np


def blend_towards(image: np.ndarray, alpha: np.ndarray, colour: float | Sequence[float]) -> np.ndarray:
    """uint8 image + alpha·(colour − image): alpha H×W in [0, 1], colour a value or an RGB triple."""
    scene = image.astype(np.float32)
    # In place on one temporary: fresh 0.8 MB arrays cost more (page faults) than the arithmetic.
    layer = np.subtract(np.asarray(colour, dtype=np.float32), scene)
    layer *= alpha[..., None]
    layer += scene
    return cv2.convertScaleAbs(layer)
