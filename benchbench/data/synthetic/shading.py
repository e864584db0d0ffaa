"""The colour of a lit surface: ambient light, the sun, the camera's LED and a glint on polished steel."""

from __future__ import annotations

import numpy as np

AMBIENT = 0.45
SUN = 0.45
"""Diffuse share of the sun, at normal incidence."""
LED = 0.35
"""Diffuse share of the LED beside the lens, lighting what faces the camera."""
GLINT_POWER = 12
"""Sharpness of the sun's highlight (Blinn–Phong exponent)."""


def shade(albedo: np.ndarray, normals: np.ndarray, points: np.ndarray, gloss: np.ndarray, sun: np.ndarray,
          eye: np.ndarray) -> np.ndarray:
    """Colours (N, 3) in 0..255 of N surfaces (albedo (N, 3), normals and points (N, 3), gloss (N,)) seen from `eye`."""
    n = normals / (np.linalg.norm(normals, axis=1, keepdims=True) + 1e-12)
    view = eye - points
    view /= np.linalg.norm(view, axis=1, keepdims=True) + 1e-12
    diffuse = AMBIENT + SUN * np.maximum(0.0, n @ sun) + LED * np.maximum(0.0, np.sum(n * view, axis=1))
    half = sun + view
    half /= np.linalg.norm(half, axis=1, keepdims=True) + 1e-12
    glint = gloss * np.maximum(0.0, np.sum(n * half, axis=1)) ** GLINT_POWER
    return np.clip((albedo * diffuse[:, None] + glint[:, None]) * 255.0, 0, 255)
