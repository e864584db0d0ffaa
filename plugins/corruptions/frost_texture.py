"""A procedural frosted-glass texture (ice opacity): rime haze, branching ice needles and grains, drawn with OpenCV.

Nothing is downloaded or copied: the texture is grown from a seed. Ice crystallises in a
hexagonal lattice, so side branches leave each needle at ±60°.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from benchbench_plugins.corruptions.fractal import plasma_fractal


@dataclass(frozen=True)
class FrostRecipe:
    """How a texture is grown; sizes in pixels of the texture."""

    size: int = 512
    crystals_per_megapixel: float = 300.0
    needle_length: tuple[float, float] = (30.0, 110.0)
    depth: int = 4
    haze: float = 0.45
    grains_per_megapixel: float = 6000.0


@lru_cache(maxsize=16)
def frost_texture(recipe: FrostRecipe, seed: int) -> np.ndarray:
    """A recipe.size² uint8 ice intensity (its opacity), the same for the same recipe and seed."""
    rng = np.random.default_rng([seed, recipe.size])
    size = recipe.size
    ice = np.zeros((size, size), dtype=np.float32)
    crystals = int(recipe.crystals_per_megapixel * size * size / 1e6)
    for _ in range(crystals):
        start = rng.uniform(0, size, 2)
        grow_needle(ice, rng, start, rng.uniform(0, 2 * np.pi), rng.uniform(*recipe.needle_length), recipe.depth)
    grains = int(recipe.grains_per_megapixel * size * size / 1e6)
    ys, xs = rng.integers(0, size, (2, grains))
    np.maximum.at(ice, (ys, xs), rng.uniform(0.3, 0.9, grains).astype(np.float32))
    ice = cv2.GaussianBlur(ice, (0, 0), 0.6)
    glow = cv2.GaussianBlur(ice, (0, 0), 2.5)
    haze = recipe.haze * plasma_fractal(size, 1.8, rng)
    intensity = np.clip(0.9 * ice + 0.8 * glow + haze, 0.0, 1.0)
    return np.rint(intensity * 255.0).astype(np.uint8)


def grow_needle(ice: np.ndarray, rng: np.random.Generator, start: np.ndarray, angle: float, length: float, depth: int) -> None:
    """Draw one needle and, recursively, its side branches at ±60° into `ice` (float32, in place)."""
    direction = np.array([np.cos(angle), np.sin(angle)])
    end = start + length * direction
    brightness = float(rng.uniform(0.45, 1.0))
    cv2.line(ice, to_fixed(start), to_fixed(end), brightness, 1, cv2.LINE_AA, shift=4)
    if depth <= 1 or length < 4:
        return
    for t in np.sort(rng.uniform(0.1, 0.9, int(rng.integers(3, 8)))):
        for side in (-1.0, 1.0):
            if rng.random() < 0.75:
                branch_angle = angle + side * np.pi / 3 + rng.normal(0.0, 0.1)
                branch_length = length * (1 - t) * rng.uniform(0.3, 0.6)
                grow_needle(ice, rng, start + t * length * direction, branch_angle, branch_length, depth - 1)


def to_fixed(point: np.ndarray) -> tuple[int, int]:
    """A float (x, y) as the 4-bit fixed-point integers cv2 drawing takes with shift=4."""
    return int(round(point[0] * 16)), int(round(point[1] * 16))
