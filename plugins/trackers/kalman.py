"""The `kalman` tracker: constant-velocity Kalman filters on the points, with the rules of Tab. 3 as gates.

The rule engine passes small jitter through untouched (the paper's Fig. 11). Here each frame's
detection updates independent constant-velocity Kalman filters on six channels: the displacement
D = x_w − x_r1 itself (so its estimate depends on P_w and P_r1 only, as the raw D does: errors of
P_r2 cannot leak into it), the rail-head centre (x_r1 + x_r2)/2 and width x_r2 − x_r1 (nearly
constant: small process noise), and the three y coordinates. The output points are rebuilt from
them: x_r1 = centre − width/2, x_r2 = x_r1 + width, x_w = x_r1 + D.

Gates: a detection that breaks a rule at TH0 is not used (the frame is "inherited": its points
are the filter's prediction with the velocity faded, by default the last estimate held), one
between TH1 and TH0 is used with a much inflated measurement noise ("corrected"). Outliers below
TH0 are caught by an innovation gate on the lateral channels, which lets a detection through as
real motion once it persists for `gate_reacquire_frames` frames; a chain of detections rejected
by the relative rules only restarts the filters (Reacquisition, as in the rule engine). Because
the measurement noise is the detector's jitter, the gain stays high: a real lateral step of a few
mm is followed within one or two frames, larger ones within three
(tests/test_trackers_kalman.py checks the step response).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchbench.core.contracts import Calibration, PluginConfig, Tracker, TrackStep
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, found, positive
from benchbench.core.plausibility import (
    ACCEPTED,
    NONFINITE_CHECK,
    REACQUIRED_CHECK,
    PlausibilityConfig,
    Reacquisition,
    Reference,
    RuleCheck,
    Rules,
    check_scale,
    frame_interval,
    is_finite,
)

GATE = "gate"
"""Fired-rule name of a detection rejected by the innovation gate."""
LATERAL_CHANNELS = (0, 1, 2)
"""Channels the innovation gate watches: displacement, rail-head centre, width."""


class ConstantVelocity:
    """A 1-D constant-velocity Kalman filter with white-noise acceleration, on plain floats."""

    __slots__ = ("accel_var", "position", "velocity", "p00", "p01", "p11")

    def __init__(self, accel_var: float, position: float, position_var: float, velocity_var: float) -> None:
        self.accel_var = accel_var
        self.position = position
        self.velocity = 0.0
        self.p00, self.p01, self.p11 = position_var, 0.0, velocity_var

    def predict(self, dt: float) -> None:
        """Advance the state by dt seconds."""
        q = self.accel_var
        dt2 = dt * dt
        self.position += self.velocity * dt
        p00, p01, p11 = self.p00, self.p01, self.p11
        self.p00 = p00 + 2.0 * dt * p01 + dt2 * p11 + 0.25 * q * dt2 * dt2
        self.p01 = p01 + dt * p11 + 0.5 * q * dt2 * dt
        self.p11 = p11 + q * dt2

    def update(self, measurement: float, measurement_var: float) -> None:
        """Fuse one measurement of the position."""
        p00, p01 = self.p00, self.p01
        s = p00 + measurement_var
        k0, k1 = p00 / s, p01 / s
        innovation = measurement - self.position
        self.position += k0 * innovation
        self.velocity += k1 * innovation
        self.p00 = (1.0 - k0) * p00
        self.p01 = (1.0 - k0) * p01
        self.p11 -= k1 * p01


def to_channels(points: list[list[float]]) -> tuple[float, ...]:
    """Displacement x_w − x_r1, rail-head centre, width, y_w, y_r1, y_r2 of a point list (px)."""
    (xw, yw), (x1, y1), (x2, y2) = points
    return (xw - x1, 0.5 * (x1 + x2), x2 - x1, yw, y1, y2)


def from_channels(c: tuple[float, ...]) -> list[list[float]]:
    """The point list of channel values (inverse of to_channels)."""
    x1 = c[1] - 0.5 * c[2]
    return [[x1 + c[0], c[3]], [x1, c[4]], [x1 + c[2], c[5]]]


def track_step(points: list[list[float]], check: RuleCheck) -> TrackStep:
    """The TrackStep of a point list and the check that decided it."""
    return TrackStep(points=np.array(points, dtype=np.float32), verdict=check.verdict, fired_rules=check.fired)


class KalmanTracker(Tracker):
    """Smooths the points with Kalman filters whose updates are gated by the rules of Tab. 3."""

    @dataclass
    class Config(PluginConfig, PlausibilityConfig):
        """Gates (PlausibilityConfig) and the filters' noise levels, in mm."""

        meas_sigma_mm: float = 0.8
        """Standard deviation of one point coordinate's detection jitter."""
        displacement_accel_sigma_mm_s2: float = 400.0
        """Acceleration noise of the displacement D (hunting, drift, at up to 3 Hz)."""
        rail_accel_sigma_mm_s2: float = 400.0
        """Acceleration noise of the rail-head centre in the image (the camera's motion over the rail)."""
        width_accel_sigma_mm_s2: float = 20.0
        """Acceleration noise of the rail-head width in the image (wear, perspective: nearly constant)."""
        y_accel_sigma_mm_s2: float = 400.0
        """Vertical acceleration noise of the points (vibration, wheel bounce)."""
        corrected_noise_factor: float = 100.0
        """Measurement variance × this for a detection between TH1 and TH0: such detections are mostly faulty,
        so they nudge the estimate instead of halving the error as the rule engine's mean does."""
        coast_velocity_keep: float = 0.0
        """Share of the velocity kept per rejected frame, in [0, 1): 0 holds the estimate through a gap as the
        rule engine does; near 1 the prediction runs away during long occlusions."""
        gate_sigma: float = 3.5
        """Innovation gate in standard deviations on the lateral channels (0: off); catches outliers under TH0."""
        gate_reacquire_frames: int = 2
        """Gated frames in a row after which the detection is taken as real motion and followed."""
        initial_velocity_sigma_mm_s: float = 100.0
        """Uncertainty of the velocity at a sequence's first frame."""

        def check(self) -> list[ConfigProblem]:
            """The gates' ranges (PlausibilityConfig) and noises: jitter and velocity positive, accelerations >= 0."""
            accelerations = ("displacement_accel_sigma_mm_s2", "rail_accel_sigma_mm_s2", "width_accel_sigma_mm_s2",
                             "y_accel_sigma_mm_s2")
            return [*super().check(), *found(
                positive("meas_sigma_mm", self.meas_sigma_mm),
                *(at_least(key, getattr(self, key), 0) for key in accelerations),
                at_least("corrected_noise_factor", self.corrected_noise_factor, 1),
                None if 0 <= self.coast_velocity_keep < 1 else ConfigProblem("coast_velocity_keep", self.coast_velocity_keep, "a number in [0, 1)"),
                at_least("gate_sigma", self.gate_sigma, 0),
                at_least("gate_reacquire_frames", self.gate_reacquire_frames, 0, integer=True),
                positive("initial_velocity_sigma_mm_s", self.initial_velocity_sigma_mm_s),
            )]

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        self.rules = Rules(config)
        self.reacquisition = Reacquisition(self.rules)
        self.reset(Calibration(mm_per_px=1.0))

    def reset(self, calibration: Calibration) -> None:
        """Start a sequence: filters are created on its first finite detection."""
        cfg = self.config
        check_scale(calibration.mm_per_px, calibration.fps)
        self.mm_per_px = calibration.mm_per_px
        self.fps = calibration.fps
        self.reference: Reference | None = None
        px2 = 1.0 / (calibration.mm_per_px * calibration.mm_per_px)
        r = cfg.meas_sigma_mm * cfg.meas_sigma_mm * px2
        # Measurement variance per channel: D and width are differences of two points, centre a mean.
        self.meas_var = (2.0 * r, 0.5 * r, 2.0 * r, r, r, r)
        self.accel_var = tuple(
            s * s * px2
            for s in (cfg.displacement_accel_sigma_mm_s2, cfg.rail_accel_sigma_mm_s2, cfg.width_accel_sigma_mm_s2)
            + (cfg.y_accel_sigma_mm_s2,) * 3
        )
        self.velocity_var = cfg.initial_velocity_sigma_mm_s ** 2 * px2
        self.filters: list[ConstantVelocity] = []
        self.previous: list[list[float]] | None = None
        self.t_previous: float | None = None
        self.reacquisition.reset()
        self.gated_run = 0

    def update(self, points: np.ndarray, t: float) -> TrackStep:
        """This frame's filtered points, with the verdict of the gates and the rules that fired."""
        detection = np.asarray(points, dtype=np.float64).reshape(3, 2).tolist()
        interval = frame_interval(t, self.t_previous, self.fps)
        self.t_previous = t
        if not self.filters:
            if not is_finite(detection):
                return track_step(detection, NONFINITE_CHECK)
            self.start(detection)
            return track_step(detection, ACCEPTED)
        check = NONFINITE_CHECK if not is_finite(detection) else self.rules.check(
            self.previous, detection, self.reference, self.mm_per_px, interval
        )
        if check.rejected and self.reacquisition.rejected(detection, check, self.reference, self.mm_per_px, interval):
            self.start(detection)
            return track_step(detection, REACQUIRED_CHECK)
        if check.rejected:
            self.coast()
        for f in self.filters:
            f.predict(interval)
        if not check.rejected:
            channels = to_channels(detection)
            factor = self.config.corrected_noise_factor if check.corrected else 1.0
            if self.gated(channels, factor):
                check = RuleCheck(corrected=check.corrected, rejected=(GATE,))
                self.coast()
            else:
                for f, z, r in zip(self.filters, channels, self.meas_var):
                    f.update(z, r * factor)
                self.reacquisition.used(detection)
        self.previous = from_channels(tuple(f.position for f in self.filters))
        return track_step(self.previous, check)

    def coast(self) -> None:
        """A rejected frame: let the velocity fade, so that a gap is bridged by holding, not extrapolating."""
        keep = self.config.coast_velocity_keep
        for f in self.filters:
            f.velocity *= keep

    def gated(self, channels: tuple[float, ...], factor: float) -> bool:
        """True if a lateral channel's innovation is beyond the gate (the frame is rejected).

        After `gate_reacquire_frames` gated frames in a row the detection is taken as real motion:
        the gated channels restart at it, and the frame is not rejected.
        """
        limit = self.config.gate_sigma
        if limit <= 0:
            return False
        outside = [
            k for k in LATERAL_CHANNELS
            if (channels[k] - self.filters[k].position) ** 2 > limit * limit * (self.filters[k].p00 + self.meas_var[k] * factor)
        ]
        if not outside:
            self.gated_run = 0
            return False
        if self.gated_run < self.config.gate_reacquire_frames:
            self.gated_run += 1
            return True
        for k in outside:
            self.filters[k] = ConstantVelocity(self.accel_var[k], channels[k], self.meas_var[k], self.velocity_var)
        self.gated_run = 0
        return False

    def start(self, detection: list[list[float]]) -> None:
        """Create the filters at a detection: a sequence's first, or one that re-acquires (reference kept)."""
        if self.reference is None:
            self.reference = Reference.of(detection)
        self.filters = [
            ConstantVelocity(q, z, r, self.velocity_var)
            for q, z, r in zip(self.accel_var, to_channels(detection), self.meas_var)
        ]
        self.previous = detection
        self.reacquisition.used(detection)
        self.gated_run = 0
