"""The `none` tracker: every detection is accepted as it is (the paper's "without rule engine")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchbench.core.contracts import Calibration, PluginConfig, Tracker, TrackStep
from benchbench.core.keypoints import as_keypoints


class NoTracker(Tracker):
    """Passes the detector's points through unchanged."""

    @dataclass
    class Config(PluginConfig):
        """No options."""

    def reset(self, calibration: Calibration) -> None:
        """Nothing to remember between frames."""

    def update(self, points: np.ndarray, t: float) -> TrackStep:
        """The detection itself, accepted."""
        return TrackStep(points=as_keypoints(points).copy(), verdict="accepted")
