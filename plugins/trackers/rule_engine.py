"""The `rule_engine` tracker: the paper's Step 3 (Sect. 3.3, Tab. 3).

Each frame's detection is checked against the five rules of Tab. 3 (benchbench.core.plausibility,
where the readings of the table are written down): accepted below TH1, corrected to the mean of the
previous and current points between TH1 and TH0 (rules 1–3), inherited from the previous frame
beyond TH0 (any rule). A chain of `reacquire_frames` rejected detections that break only the
relative rules (2, 4, 5) but are plausible among themselves restarts tracking (an addition to the
paper, against lock-out after a long occlusion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchbench.core.contracts import Calibration, PluginConfig, Tracker, TrackStep
from benchbench.core.plausibility import PlausibilityConfig, RuleEngine


class RuleEngineTracker(Tracker):
    """Accepts, corrects or inherits each frame's points by the rules of Tab. 3."""

    @dataclass
    class Config(PluginConfig, PlausibilityConfig):
        """The thresholds of Tab. 3 (see PlausibilityConfig)."""

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        self.engine = RuleEngine(config)

    def reset(self, calibration: Calibration) -> None:
        """Start a sequence: scale and frame rate; its first finite detection is the reference of rules 1 and 3."""
        self.engine.reset(calibration.mm_per_px, calibration.fps)

    def update(self, points: np.ndarray, t: float) -> TrackStep:
        """This frame's points after the rules, with the verdict and the rules that fired."""
        out, check = self.engine.step(np.asarray(points, dtype=np.float64).reshape(3, 2).tolist(), t)
        return TrackStep(points=np.array(out, dtype=np.float32), verdict=check.verdict, fired_rules=check.fired)
