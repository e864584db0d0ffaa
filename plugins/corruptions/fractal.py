"""Plasma fractal by the diamond-square algorithm, vectorised over each level of the grid."""

from __future__ import annotations

import numpy as np

from benchbench_plugins.corruptions.sampling import uniform_u16


def plasma_fractal(size: int, decay: float, rng: np.random.Generator) -> np.ndarray:
    """A size×size (power of two) float32 plasma in [0, 1]; the amplitude of each finer level is
    the previous one divided by `decay` (smaller decay: rougher). Wraps around at the edges."""
    if size < 2 or size & (size - 1):
        raise ValueError(f"plasma size must be a power of two ≥ 2, got {size}")
    plasma = np.zeros((size, size), dtype=np.float32)
    step, amplitude = size, 1.0
    while step >= 2:
        half = step // 2
        amplitude /= decay
        corners = plasma[::step, ::step]
        right = np.roll(corners, -1, axis=1)
        corner_sum = corners + right + np.roll(corners, -1, axis=0) + np.roll(right, -1, axis=0)
        centres = corner_sum / 4 + wobble(rng, corners.shape, amplitude)
        plasma[half::step, half::step] = centres
        # Diamond step: each edge midpoint is the mean of its two corners and the two centres beside it.
        top = (corners + right + centres + np.roll(centres, 1, axis=0)) / 4
        left = (corners + np.roll(corners, -1, axis=0) + centres + np.roll(centres, 1, axis=1)) / 4
        plasma[::step, half::step] = top + wobble(rng, corners.shape, amplitude)
        plasma[half::step, ::step] = left + wobble(rng, corners.shape, amplitude)
        step = half
    plasma -= plasma.min()
    plasma /= max(float(plasma.max()), 1e-12)
    return plasma


def wobble(rng: np.random.Generator, shape: tuple[int, int], amplitude: float) -> np.ndarray:
    """Uniform float32 noise in [-amplitude, amplitude]."""
    return (uniform_u16(rng, shape).astype(np.float32) - 32767.5) * np.float32(amplitude / 32767.5)
