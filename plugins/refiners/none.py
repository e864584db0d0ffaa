"""The `none` refiner: the detector's points as they are."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchbench.core.contracts import PluginConfig, Refiner


class NoRefiner(Refiner):
    """Passes the detector's points through unchanged."""

    @dataclass
    class Config(PluginConfig):
        """No options."""

    def refine(self, images: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The points themselves."""
        return points
