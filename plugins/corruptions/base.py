"""What every built-in corruption shares: input checks, severity tables, the photometric call."""

from __future__ import annotations

from abc import abstractmethod
from typing import Sequence

import numpy as np

from benchbench.core.contracts import Corruption


def check_image(image: np.ndarray) -> np.ndarray:
    """The image itself if it is H×W×3 uint8; a ValueError naming what is wrong otherwise."""
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        described = f"{image.dtype} {image.shape}" if isinstance(image, np.ndarray) else type(image).__name__
        raise ValueError(f"corruptions take H×W×3 uint8 RGB images, got {described}")
    return image


def level(table: Sequence, severity: int) -> object:
    """The entry of a per-severity parameter table for severity 1..len(table)."""
    if not 1 <= int(severity) <= len(table):
        raise ValueError(f"severity must be in 1..{len(table)}, got {severity}")
    return table[int(severity) - 1]


def band(table: Sequence[float], severity: int, u: float) -> float:
    """A magnitude in severity's band (table[s-2], table[s]] at position u ∈ [0, 1].

    The bands of severities 1..5 tile [0, table[-1]], so a severity range drawn uniformly covers
    the whole range (training) while each severity stays distinct and growing (testing).
    """
    high = float(level(table, severity))
    low = float(table[int(severity) - 2]) if int(severity) > 1 else 0.0
    return low + float(u) * (high - low)


class PhotometricCorruption(Corruption):
    """A corruption of pixel values only: keypoints pass through untouched."""

    def __call__(
        self,
        image: np.ndarray,
        severity: int,
        rng: np.random.Generator,
        keypoints: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The corrupted copy of the image and the same keypoints."""
        return self.apply(check_image(image), int(severity), rng), keypoints

    @abstractmethod
    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """The corrupted image (a new H×W×3 uint8 array)."""
