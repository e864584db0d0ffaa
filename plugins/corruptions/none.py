"""The identity corruption: the clean image."""

from __future__ import annotations

import numpy as np

from benchbench.core.contracts import Corruption
from benchbench_plugins.corruptions.base import check_image


class NoCorruption(Corruption):
    """Returns the image and keypoints as given (no copy)."""

    def __call__(
        self,
        image: np.ndarray,
        severity: int,
        rng: np.random.Generator,
        keypoints: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The input, unchanged."""
        return check_image(image), keypoints
