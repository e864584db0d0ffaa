"""What the frame-aware trackers share: where the bands lie about the points, a detection's variance, a frame's step.

The wheel's band is the flange's outline above P_w; the rail's is the rail head from P_r1 to P_r2
in a few rows about their row (one band for both edges: the gauge-side edge alone is too faint in
shadow to match). Both stay in view while the background runs past.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchbench.core.contracts import TrackStep
from benchbench.core.plausibility import RuleCheck
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, positive
from benchbench_plugins.trackers.registration import Band

UNREGISTERED = "unregistered"
"""Fired-rule mark of a frame whose wheel or rail band could not be registered."""
WHEEL, RAIL = 0, 1
"""The two bands, by the index of their first point."""
BAND_POINTS: tuple[list[int], list[int]] = ([0], [1, 2])
"""The points each band moves: the wheel's P_w, the rail's P_r1 and P_r2."""


@dataclass
class BandOptions:
    """Where the bands lie about the points, the smoothing before their x-gradient, and how far a detection is trusted."""

    blur_sigma_px: float = 1.0
    """Gaussian smoothing before the x-gradient, px."""
    wheel_band_px: tuple[int, int, int, int] = (-42, 22, -80, -4)
    """The wheel's band relative to P_w: left, right, top, bottom (the flange's outline above the tip)."""
    rail_margin_px: int = 12
    """Columns beyond P_r1 and P_r2 in the rail head's band."""
    rail_rows_px: tuple[int, int] = (-3, 3)
    """The rail head's band's top and bottom relative to the rail points' row."""
    detector_sigma_mm: float = 4.0
    """Standard deviation of a detected x: how far the detector is trusted."""
    corrected_noise_factor: float = 100.0
    """Measurement variance × this for a detection the rule engine corrects (between TH1 and TH0)."""

    def band_problems(self) -> list[ConfigProblem | None]:
        """A smoothing of ≥ 0 px, a positive detector sigma, a corrected detection's factor of ≥ 1."""
        return [at_least("blur_sigma_px", self.blur_sigma_px, 0), positive("detector_sigma_mm", self.detector_sigma_mm),
                at_least("corrected_noise_factor", self.corrected_noise_factor, 1)]


def detection_variance(options: BandOptions, check: RuleCheck, mm_per_px: float) -> float:
    """The variance (px²) of a detected x: infinite where the rules reject it, × corrected_noise_factor where they correct it."""
    if check.rejected:
        return float("inf")
    return (options.detector_sigma_mm / mm_per_px) ** 2 * (options.corrected_noise_factor if check.corrected else 1.0)


def band_about(options: BandOptions, which: int, x: np.ndarray, row: float, shape: tuple[int, ...]) -> Band:
    """The wheel's (WHEEL) or the rail head's (RAIL) band about the x's (3,) of the points and their band's row."""
    if which == WHEEL:
        left, right, top, bottom = options.wheel_band_px
        return Band.clipped(x[0] + left, x[0] + right, row + top, row + bottom, shape)
    margin = options.rail_margin_px
    top, bottom = options.rail_rows_px
    low, high = sorted(x[1:])
    return Band.clipped(low - margin, high + margin, row + top, row + bottom, shape)


def frame_step(points: np.ndarray, check: RuleCheck, registered: bool) -> TrackStep:
    """A frame's TrackStep: the rule engine's verdict, `unregistered` marked where a band was not registered, and
    `corrected` where the images moved points whose detection the rules rejected."""
    if not registered:
        return TrackStep(points=points.astype(np.float32), verdict=check.verdict, fired_rules=check.fired + (UNREGISTERED,))
    verdict = "corrected" if check.rejected else check.verdict
    return TrackStep(points=points.astype(np.float32), verdict=verdict, fired_rules=check.fired)
