"""Lighting: brightness (sunny, HLS lightness raised) and darkness (shady, HLS lightness scaled down).

Changing HLS lightness alone at a fixed HLS saturation changes chroma (colourfulness) by the
ratio of (1 − |2L − 1|) before and after: dark pixels raised to mid lightness would turn their
faint noise into vivid colour. The saturation is therefore remapped with the lightness so that
chroma is kept (brightness) or scaled with the light (darkness, as a shadow scales all of it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np

from benchbench.core.contracts import CorruptionConfig
from benchbench_plugins.corruptions.base import PhotometricCorruption, level


def relight(image: np.ndarray, gain: float, offset: float) -> np.ndarray:
    """The image with HLS lightness L -> gain·L + offset (shares of full scale), chroma × gain."""
    lightness_lut, saturation_lut = relight_tables(gain, offset)
    hls = cv2.cvtColor(image, cv2.COLOR_RGB2HLS)
    lightness, saturation = hls[..., 1], hls[..., 2]
    index = (lightness.astype(np.uint16) << 8) | saturation
    hls[..., 2] = np.take(saturation_lut, index)
    hls[..., 1] = cv2.LUT(lightness, lightness_lut)
    return cv2.cvtColor(hls, cv2.COLOR_HLS2RGB)


@lru_cache(maxsize=64)
def relight_tables(gain: float, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """(256,) lightness table and (65536,) saturation table indexed by L·256 + S."""
    before = np.arange(256, dtype=np.float64) / 255
    after = np.clip(gain * before + offset, 0.0, 1.0)
    lightness_lut = np.rint(after * 255).astype(np.uint8)
    span_before = 1 - np.abs(2 * before - 1)
    span_after = 1 - np.abs(2 * lightness_lut.astype(np.float64) / 255 - 1)
    chroma_gain = min(gain, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(span_after > 0, chroma_gain * span_before / span_after, 0.0)
    saturation = np.arange(256, dtype=np.float64)[None, :] * ratio[:, None]
    return lightness_lut, np.clip(np.rint(saturation), 0, 255).astype(np.uint8).ravel()


class Brightness(PhotometricCorruption):
    """Sun: HLS lightness raised by `shift[severity - 1]` of full scale (ImageNet-C brightness,
    in HLS as the paper has it), chroma kept."""

    @dataclass
    class Config(CorruptionConfig):
        shift: list[float] = field(default_factory=lambda: [0.1, 0.2, 0.3, 0.4, 0.5])

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Brighter image."""
        return relight(image, 1.0, float(level(self.config.shift, severity)))


class Darkness(PhotometricCorruption):
    """Shade: HLS lightness multiplied by `gain[severity - 1]`, chroma with it.

    A shadow scales the light reaching the scene, so darkness scales lightness rather than
    subtracting from it (which would flatten every dark region to black).
    """

    @dataclass
    class Config(CorruptionConfig):
        gain: list[float] = field(default_factory=lambda: [0.8, 0.65, 0.5, 0.38, 0.27])

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Darker image."""
        return relight(image, float(level(self.config.gain, severity)), 0.0)
