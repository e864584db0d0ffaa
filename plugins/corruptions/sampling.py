"""Cheap random draws from a Generator: uniform bytes mapped through quantile tables.

numpy's standard_normal costs about 14 ns a number on this machine, random bytes about 1 ns;
mapping 16-bit uniforms through an inverse-CDF table gives the same distribution (quantised to
65,536 equiprobable values, tails cut at 4.2 σ) ten times faster, and stays seeded by the rng.
"""

from __future__ import annotations

from functools import lru_cache
from statistics import NormalDist

import numpy as np


def uniform_u16(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Independent uniform integers 0..65535 of the given shape."""
    count = int(np.prod(shape))
    return np.frombuffer(rng.bytes(2 * count), dtype=np.uint16).reshape(shape)


@lru_cache(maxsize=1)
def normal_quantiles() -> np.ndarray:
    """Standard normal inverse CDF at the 65,536 mid-quantiles (k + 0.5) / 65536, float32."""
    dist = NormalDist()
    return np.array([dist.inv_cdf((k + 0.5) / 65536) for k in range(65536)], dtype=np.float32)


def standard_normal(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Standard normal float32 numbers of the given shape."""
    return np.take(normal_quantiles(), uniform_u16(rng, shape))
