"""A geometric corruption: rolls the image sideways by `step` pixels per severity level."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchbench.core.contracts import Corruption, CorruptionConfig


@dataclass
class RollConfig(CorruptionConfig):
    """Pixels per severity level."""

    step: int = 2


class Roll(Corruption):
    """Circular horizontal shift; keypoints move with the image."""

    Config = RollConfig
    geometric = True

    def __call__(
        self,
        image: np.ndarray,
        severity: int,
        rng: np.random.Generator,
        keypoints: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Rolled image and keypoints."""
        shift = self.config.step * int(severity)
        rolled = np.roll(image, shift, axis=1)
        if keypoints is None:
            return rolled, None
        moved = keypoints.copy()
        moved[:, 0] = (moved[:, 0] + shift) % image.shape[1]
        return rolled, moved
