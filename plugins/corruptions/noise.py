"""Sensor noise: gaussian_noise, shot_noise (Poisson photon counting), impulse_noise (salt and pepper).

Each noise acts on every channel value independently, so for one severity the output value is a
function of the input value and one uniform draw. That function is tabulated once per severity
(256 input values × `levels` equiprobable quantiles of the noise) and applied as one lookup per
value: exact in distribution up to the quantile resolution, and about five times faster than
drawing normal or Poisson numbers per pixel.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass, field
from statistics import NormalDist

import numpy as np

from benchbench.core.contracts import CorruptionConfig
from benchbench_plugins.corruptions.base import PhotometricCorruption, level
from benchbench_plugins.corruptions.sampling import uniform_u16


@dataclass
class NoiseConfig(CorruptionConfig):
    """Quantile resolution shared by the noises (a power of two up to 65536)."""

    levels: int = 1024


class QuantileNoise(PhotometricCorruption):
    """Per-value noise applied through a (256, levels) lookup table per severity."""

    Config = NoiseConfig

    def __init__(self, config: NoiseConfig) -> None:
        super().__init__(config)
        self._tables: dict[int, np.ndarray] = {}

    @property
    def _bits(self) -> int:
        levels = int(self.config.levels)
        if levels < 2 or levels > 65536 or levels & (levels - 1):
            raise ValueError(f"levels must be a power of two in 2..65536, got {levels}")
        return levels.bit_length() - 1

    def quantiles(self) -> np.ndarray:
        """The mid-quantiles (k + 0.5) / levels at which each table column is evaluated."""
        levels = 1 << self._bits
        return (np.arange(levels, dtype=np.float64) + 0.5) / levels

    @abstractmethod
    def table(self, severity: int) -> np.ndarray:
        """(256, levels) uint8: output value for each input value and noise quantile."""

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Each channel value replaced by its table entry at a uniformly drawn quantile."""
        table = self._tables.get(severity)
        if table is None:
            table = self._tables[severity] = np.ascontiguousarray(self.table(severity)).ravel()
        bits = self._bits
        draws = uniform_u16(rng, image.shape) >> np.uint16(16 - bits)
        index = (image.astype(np.uint32) << np.uint32(bits)) | draws
        return np.take(table, index)


def values() -> np.ndarray:
    """The 256 input values as a float64 column, for building tables."""
    return np.arange(256, dtype=np.float64)[:, None]


def to_uint8(table: np.ndarray) -> np.ndarray:
    """Round and clip a float table of output values to uint8."""
    return np.clip(np.rint(table), 0, 255).astype(np.uint8)


class GaussianNoise(QuantileNoise):
    """Additive Gaussian noise of standard deviation `sigma` (fraction of full scale), paper eq. 4–5."""

    @dataclass
    class Config(NoiseConfig):
        sigma: list[float] = field(default_factory=lambda: [0.08, 0.12, 0.18, 0.26, 0.38])

    def table(self, severity: int) -> np.ndarray:
        """v + 255·σ·Φ⁻¹(q), clipped."""
        sigma = float(level(self.config.sigma, severity))
        dist = NormalDist()
        normal = np.array([dist.inv_cdf(q) for q in self.quantiles()])
        return to_uint8(values() + 255.0 * sigma * normal[None, :])


class ShotNoise(QuantileNoise):
    """Poisson noise of `photons` full-scale photon counts (fewer photons: more noise), paper eq. 6–7."""

    @dataclass
    class Config(NoiseConfig):
        photons: list[float] = field(default_factory=lambda: [60.0, 25.0, 12.0, 5.0, 3.0])

    def table(self, severity: int) -> np.ndarray:
        """255·Poisson⁻¹(q; c·v/255)/c, clipped."""
        photons = float(level(self.config.photons, severity))
        rates = values()[:, 0] * photons / 255.0
        top = int(np.ceil(photons + 12.0 * np.sqrt(photons) + 20.0))
        counts = np.arange(top + 1, dtype=np.float64)
        log_factorial = np.concatenate([[0.0], np.cumsum(np.log(counts[1:]))])
        with np.errstate(divide="ignore", invalid="ignore"):
            log_pmf = counts[None, :] * np.log(rates[:, None]) - rates[:, None] - log_factorial[None, :]
        log_pmf[0] = np.where(counts == 0, 0.0, -np.inf)
        cdf = np.cumsum(np.exp(log_pmf), axis=1)
        cdf /= cdf[:, -1:]
        quantiles = self.quantiles()
        drawn = np.stack([np.searchsorted(row, quantiles, side="left") for row in cdf])
        return to_uint8(255.0 * counts[np.minimum(drawn, top)] / photons)


class ImpulseNoise(QuantileNoise):
    """Salt and pepper: a share `amount` of the values set to 0 or 255 (half each), paper eq. 8."""

    @dataclass
    class Config(NoiseConfig):
        amount: list[float] = field(default_factory=lambda: [0.03, 0.06, 0.09, 0.17, 0.27])

    def table(self, severity: int) -> np.ndarray:
        """0 in the lowest amount/2 of quantiles, 255 in the highest amount/2, v elsewhere."""
        amount = float(level(self.config.amount, severity))
        quantiles = self.quantiles()
        table = np.repeat(values(), quantiles.size, axis=1)
        table[:, quantiles < amount / 2] = 0
        table[:, quantiles > 1 - amount / 2] = 255
        return to_uint8(table)
