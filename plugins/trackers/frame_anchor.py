"""The `frame_anchor` tracker: each band held to one key frame through occlusions, the detector fixing only the key's place.

It sees each frame's RoI crop beside the points (Tracker.wants_frames) and registers the wheel's
and the rail's bands in x (plugins/trackers/bands.py) against a key frame made once. A point's x
is then the key's place in the image (its anchor) plus the band's displacement since the key.
ΔD does not see a constant error, so the detector is needed only for the anchor: every frame the
key matches gives one more estimate of it (the detection less the displacement), and the anchor
is their running mean, in which the detector's slow errors settle into a constant instead of
reaching ΔD.

A key's template is remade once, from its first `key_frames` matches: their bands, moved back by
their displacements, give a per-pixel median, matched without the pixels that changed most
between them (what runs past behind the band), so that a fastening or ballast in the key frame
does not pull the matches.

A key is not handed over to a newer frame while it matches (every hand-over adds its error to
the anchor, so chained keys drift). It is held through frames that do not match (weeds, blur),
while the points coast on the detections, slowly, and it is matched again, at the same anchor,
when the band reappears; only after `hold_frames` frames without a match (the band's look has
changed for good: a curve, a switch) is a new key made, its anchor the current estimate. A match
counts where its correlation reaches `min_score` and it moved no further from the last one than
the band can in the frames between. The rule engine gates the detections as in `frame_flow`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from benchbench.core.contracts import Calibration, PluginConfig, Tracker, TrackStep
from benchbench.core.plausibility import PlausibilityConfig, RuleCheck, RuleEngine
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, between, found, positive
from benchbench_plugins.trackers.bands import (BAND_POINTS, RAIL, WHEEL, BandOptions, band_about, detection_variance,
                                               frame_step)
from benchbench_plugins.trackers.registration import FrameKey, prepared


@dataclass
class HeldKey:
    """One band's key frame and its anchor: the x's (1 or 2) of the band's points in the key, estimated, with their variances."""

    key: FrameKey
    anchor: np.ndarray
    variance: np.ndarray
    misses: int = 0
    """Frames since the key last matched."""


@dataclass
class Estimate:
    """The three x's being tracked and their variances (px²)."""

    x: np.ndarray
    variance: np.ndarray = field(default_factory=lambda: np.zeros(3))


class FrameAnchorTracker(Tracker):
    """Points from held key frames' registered displacements plus anchors averaged from the detections."""

    wants_frames = True

    @dataclass
    class Config(PluginConfig, PlausibilityConfig, BandOptions):
        """The rules' gates (PlausibilityConfig), the bands (BandOptions), the keys' matching and holding, the noises."""

        min_score: float = 0.6
        """Lowest normalised correlation of a band with its key that counts as a match."""
        search_px: int = 4
        """Largest x-shift searched about the band's last displacement, px."""
        wheel_step_px: float = 1.25
        """Largest change of the wheel band's displacement between consecutive matches, px (the wheel rides in the
        camera's bogie: at most 0.35 px per frame on the six synthetic sequences)."""
        rail_step_px: float = 3.75
        """Largest change of the rail band's displacement between consecutive matches, px."""
        wheel_regain_px: float = 0.3
        """The wheel's step bound grows by this × √(frames without a match), px: how far it may have moved unseen."""
        rail_regain_px: float = 1.0
        """The rail's step bound grows by this × √(frames without a match), px."""
        hold_frames: int = 300
        """Frames a key is held without a match before a new one is made."""
        wheel_lost_sigma_px: float = 0.05
        """Per-frame motion uncertainty of P_w while the wheel's band does not match (the detections then move it,
        slowly: the wheel rides in the camera's bogie)."""
        rail_lost_sigma_px: float = 0.5
        """Per-frame motion uncertainty of the rail points while the rail's band does not match: the rail sways under
        the bogie by up to about 0.5 px per frame on the synthetic sequences, so the detections take it over within
        about ten frames."""
        anchor_sigma_px: float = 0.01
        """Per-frame change of an anchor allowed for (the band's look changing slowly)."""
        key_frames: int = 8
        """Matched frames whose bands, moved back by their displacements, are the key's template (their per-pixel
        median) from then on; 1: the key frame's band alone."""
        key_unsteady_share: float = 0.3
        """Share of the template's pixels, those that changed most between its frames (what runs past behind the band,
        a passing fastening), left out of the match."""
        gate_sigma: float = 3.0
        """A detection further than this many standard deviations from the anchor's estimate is not used for it."""

        def check(self) -> list[ConfigProblem]:
            """The gates' ranges (PlausibilityConfig), positive noises and bounds, a correlation floor in [−1, 1]."""
            return [*super().check(), *found(
                *self.band_problems(),
                between("min_score", self.min_score, -1, 1),
                at_least("search_px", self.search_px, 1, integer=True),
                positive("wheel_step_px", self.wheel_step_px),
                positive("rail_step_px", self.rail_step_px),
                at_least("wheel_regain_px", self.wheel_regain_px, 0),
                at_least("rail_regain_px", self.rail_regain_px, 0),
                at_least("hold_frames", self.hold_frames, 0, integer=True),
                positive("wheel_lost_sigma_px", self.wheel_lost_sigma_px),
                positive("rail_lost_sigma_px", self.rail_lost_sigma_px),
                at_least("anchor_sigma_px", self.anchor_sigma_px, 0),
                at_least("key_frames", self.key_frames, 1, integer=True),
                between("key_unsteady_share", self.key_unsteady_share, 0, 0.9),
                positive("gate_sigma", self.gate_sigma),
            )]

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        self.engine = RuleEngine(config)
        self.reset(Calibration(mm_per_px=1.0))

    def reset(self, calibration: Calibration) -> None:
        """Start a sequence: the estimate starts at its first finite detection, the keys at the first frame after."""
        self.engine.reset(calibration.mm_per_px, calibration.fps)
        self.mm_per_px = calibration.mm_per_px
        self.estimate: Estimate | None = None
        self.keys: list[HeldKey | None] = [None, None]

    def update(self, points: np.ndarray, t: float, frame: np.ndarray | None = None) -> TrackStep:
        """This frame's points, with the rule engine's verdict (or `corrected` where the images moved them)."""
        detection = np.asarray(points, dtype=np.float64).reshape(3, 2)
        gated, check = self.engine.step(detection.tolist(), t)
        out = np.array(gated, dtype=np.float64)
        if self.estimate is None:
            if not np.isfinite(detection).all():
                return TrackStep(points=out.astype(np.float32), verdict=check.verdict, fired_rules=check.fired)
            self.estimate = Estimate(detection[:, 0].copy(), np.full(3, detection_variance(self.config, RuleCheck(),
                                                                                               self.mm_per_px)))
        image = None if frame is None else prepared(frame, self.config.blur_sigma_px)
        registered = [self.follow(which, image, detection[:, 0], check) for which in (WHEEL, RAIL)]
        out[:, 0] = self.estimate.x
        return frame_step(out, check, all(registered))

    def follow(self, which: int, image: np.ndarray | None, detected: np.ndarray, check: RuleCheck) -> bool:
        """Move the band's points by its key's match, or coast them on the detection where it does not match; whether it matched."""
        assert self.estimate is not None
        points, config, estimate = BAND_POINTS[which], self.config, self.estimate
        held = self.keys[which]
        if image is None:
            self.coast(which, detected, check)
            return False
        row = self.engine.previous[points[0]][1] if self.engine.previous is not None else 0.0
        if held is None or held.misses > config.hold_frames:
            key = FrameKey.of(image, band_about(config, which, estimate.x, row, image.shape), config.search_px,
                              config.key_frames, config.key_unsteady_share)
            if key is None:
                self.keys[which] = None
                self.coast(which, detected, check)
                return False
            self.keys[which] = HeldKey(key, estimate.x[points].copy(), estimate.variance[points].copy())
            return True
        # after misses, searched about where the coasting points say the band is now
        found = held.key.match(image, float(np.mean(estimate.x[points] - held.anchor)) if held.misses else None)
        step = config.wheel_step_px if which == WHEEL else config.rail_step_px
        regain = config.wheel_regain_px if which == WHEEL else config.rail_regain_px
        if not (found.score >= config.min_score and abs(found.dx - held.key.dx) <= step + regain * np.sqrt(held.misses)):
            held.misses += 1
            self.coast(which, detected, check)
            return False
        held.key.dx, held.misses = found.dx, 0
        if held.key.learning:
            held.key.add_view(image, found.dx)
        held.variance = held.variance + config.anchor_sigma_px**2
        measured = detection_variance(self.config, check, self.mm_per_px)
        innovation = detected[points] - found.dx - held.anchor
        usable = innovation**2 < config.gate_sigma**2 * (held.variance + measured)
        gain = np.where(usable, held.variance / (held.variance + measured), 0.0)
        held.anchor = held.anchor + gain * innovation
        held.variance = held.variance * (1.0 - gain)
        estimate.x[points] = held.anchor + found.dx
        # the anchor's own uncertainty is a constant offset, which ΔD does not see: coasting from here starts
        # from the motion's uncertainty alone
        estimate.variance[points] = 0.0
        return True

    def coast(self, which: int, detected: np.ndarray, check: RuleCheck) -> None:
        """A band's points while it does not match: held, their uncertainty growing by its lost sigma, pulled by the detection."""
        assert self.estimate is not None
        points, estimate = BAND_POINTS[which], self.estimate
        lost = self.config.wheel_lost_sigma_px if which == WHEEL else self.config.rail_lost_sigma_px
        estimate.variance[points] += lost**2
        variance = estimate.variance[points]
        gain = variance / (variance + detection_variance(self.config, check, self.mm_per_px))
        estimate.x[points] += gain * (detected[points] - estimate.x[points])
        estimate.variance[points] = variance * (1.0 - gain)
