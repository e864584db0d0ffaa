"""A tracker that shifts every point sideways by a configured amount (to show config reaching a plugin)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchbench.core.contracts import Calibration, PluginConfig, Tracker, TrackStep


@dataclass
class ShiftConfig(PluginConfig):
    """How far to shift, in pixels."""

    shift_x: float = 0.0


class ShiftTracker(Tracker):
    """Accepts frames as they are, or reports them corrected when it shifts them."""

    Config = ShiftConfig

    def reset(self, calibration: Calibration) -> None:
        """Nothing to remember between frames."""

    def update(self, points: np.ndarray, t: float) -> TrackStep:
        """The points moved by shift_x."""
        if self.config.shift_x == 0:
            return TrackStep(points=points, verdict="accepted")
        moved = points.copy()
        moved[:, 0] += self.config.shift_x
        return TrackStep(points=moved, verdict="corrected", fired_rules=("shift",))
