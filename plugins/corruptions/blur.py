"""Optical blur: defocus_blur (uniform disk PSF, paper eq. 9–10), motion_blur (linear PSF, eq. 11–12)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from benchbench.core.contracts import CorruptionConfig
from benchbench_plugins.corruptions.base import PhotometricCorruption, level
from benchbench_plugins.corruptions.kernels import convolve, disk_kernel, line_kernel


class DefocusBlur(PhotometricCorruption):
    """The image convolved with a disk of radius `radius[severity - 1]` pixels."""

    @dataclass
    class Config(CorruptionConfig):
        radius: list[float] = field(default_factory=lambda: [3.0, 4.0, 6.0, 8.0, 10.0])

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Defocused image; the disk kernel is built once per radius."""
        return convolve(image, cached_disk(float(level(self.config.radius, severity))))


@lru_cache(maxsize=32)
def cached_disk(radius: float) -> np.ndarray:
    """disk_kernel(radius), kept between calls."""
    return disk_kernel(radius)


class MotionBlur(PhotometricCorruption):
    """The image smeared along a random direction over `length[severity - 1]` pixels.

    The line is centred on each pixel, so the blur smears without shifting the scene: keypoints
    stay valid.
    """

    @dataclass
    class Config(CorruptionConfig):
        length: list[float] = field(default_factory=lambda: [6.0, 10.0, 16.0, 24.0, 30.0])
        angle_deg: list[float] = field(default_factory=lambda: [-90.0, 90.0])
        """Range the direction is drawn from (degrees, counter-clockwise from +x); a line is
        symmetric, so [-90, 90] covers every direction."""

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Motion-blurred image along a direction drawn from angle_deg."""
        low, high = self.config.angle_deg
        angle = float(rng.uniform(low, high))
        return convolve(image, line_kernel(float(level(self.config.length, severity)), angle), reuse=False)
