"""Lighting: brightness (sunny, HLS lightness raised) and darkness (shady, HLS lightness scaled down)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np

from benchbench.contracts import CorruptionConfig
from benchbench_plugins.corruptions.base import PhotometricCorruption, level


def with_lightness(image: np.ndarray, lut: np.ndarray) -> np.ndarray:
    """The image with its HLS lightness mapped through a 256-entry lookup table."""
    hls = cv2.cvtColor(image, cv2.COLOR_RGB2HLS)
    hls[..., 1] = cv2.LUT(hls[..., 1], lut)
    return cv2.cvtColor(hls, cv2.COLOR_HLS2RGB)


@lru_cache(maxsize=64)
def lightness_lut(gain: float, offset: float) -> np.ndarray:
    """Lookup table L -> clip(gain·L + 255·offset)."""
    values = np.arange(256, dtype=np.float64) * gain + 255.0 * offset
    return np.clip(np.rint(values), 0, 255).astype(np.uint8)


class Brightness(PhotometricCorruption):
    """Sun: HLS lightness raised by `shift[severity - 1]` of full scale (ImageNet-C brightness)."""

    @dataclass
    class Config(CorruptionConfig):
        shift: list[float] = field(default_factory=lambda: [0.1, 0.2, 0.3, 0.4, 0.5])

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Brighter image."""
        return with_lightness(image, lightness_lut(1.0, float(level(self.config.shift, severity))))


class Darkness(PhotometricCorruption):
    """Shade: HLS lightness multiplied by `gain[severity - 1]`.

    A shadow scales the light reaching the scene, so darkness scales lightness rather than
    subtracting from it (which would flatten every dark region to black).
    """

    @dataclass
    class Config(CorruptionConfig):
        gain: list[float] = field(default_factory=lambda: [0.8, 0.65, 0.5, 0.38, 0.27])

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Darker image."""
        return with_lightness(image, lightness_lut(float(level(self.config.gain, severity)), 0.0))
