"""The `frame_flow` tracker: the image shift of the wheel and the rail for the motion, the detector for the level.

It sees each frame's RoI crop beside the points (Tracker.wants_frames). Two bands of the crop are
registered in x at sub-pixel precision (plugins/trackers/registration.py): the flange's outline
above P_w, and the rail head from P_r1 to P_r2 in a few rows about their row (one band for both
edges: the gauge-side edge alone is too faint in shadow to match), which stay in view while the
background runs past. Each band is matched against a key frame, not the frame before, so that
the errors of the shifts do not add up into a drift while the key holds; a band whose match
falls below `min_score` (occlusion, blur) or runs out of its search range takes the current
frame as its new key.

The three x's are fused by Kalman filters whose prediction is the measured shift (the wheel's
for x_w, the rail's for x_r1 and x_r2) and whose measurement is the detection: the detector
sets the level and the images the motion. The detection is gated by the rule engine (Tab. 3): a
detection it rejects is not used, one it corrects barely. The y's are the rule engine's. A frame
whose bands cannot be registered keeps the rule engine's verdict, its x's held with a growing
uncertainty (fired rule `unregistered`); a registered frame whose detection was not used is
`corrected`: its points moved with the images.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchbench.core.contracts import Calibration, PluginConfig, Tracker, TrackStep
from benchbench.core.plausibility import PlausibilityConfig, RuleCheck, RuleEngine
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, between, found, positive
from benchbench_plugins.trackers.bands import BandOptions, band_about, detection_variance, frame_step
from benchbench_plugins.trackers.registration import Band, StructureKey, band_shift, prepared


@dataclass
class KeyedBand:
    """One band's key frame: its prepared image, the band's place in it, and the last shift measured from it."""

    image: np.ndarray
    band: Band
    last_dx: float = 0.0


class FrameFlowTracker(Tracker):
    """Fuses the registered shifts of the wheel's and the rail's outlines with the detected points."""

    wants_frames = True

    @dataclass
    class Config(PluginConfig, PlausibilityConfig, BandOptions):
        """The rules' gates (PlausibilityConfig), the bands (BandOptions), the registration and the filter's noises."""

        shift_sigma_px: float = 0.05
        """Standard deviation of one frame's registered shift increment."""
        lost_sigma_px: float = 1.0
        """Per-frame motion uncertainty of a band that could not be registered."""
        min_score: float = 0.8
        """Lowest normalised correlation at which a band counts as registered. Lower floors let weeds passing over
        a band through, whose false shifts add up from key to key."""
        search_px: int = 4
        """Largest x-shift searched from the key frame, px."""
        wheel_max_step_px: float = 0.5
        """Largest x-shift of the wheel's band from one frame to the next that counts as the wheel's motion; a larger one
        is not used (the band unregistered). The wheel rides in the camera's bogie and moves little between frames (at
        most 0.35 px on the six synthetic sequences), so such a step is something else matched as if it moved: weeds
        passing over the band, whose false shifts would otherwise add up."""
        rail_key_frames: int = 1
        """Frames whose per-pixel median is the rail head's key (1: one frame, matched in x on all its pixels). With
        several, what runs past behind the rail drops out of the key; it is matched on its strongest gradients
        (`rail_key_mask`) over ±1 row too, registers from `rail_min_score`, and is kept through `rail_key_patience`
        frames that do not match; while a key is made, the rail counts as unregistered."""
        rail_key_mask: float = 0.6
        """Share of a median key's pixels, those of the weakest gradient, left out of the match."""
        rail_min_score: float = 0.5
        """Lowest correlation at which a median key registers."""
        rail_key_patience: int = 8
        """Frames in a row a median key may fail to match before a new one is made."""

        def check(self) -> list[ConfigProblem]:
            """The gates' ranges (PlausibilityConfig), positive noises, a correlation floor in [−1, 1], a search of ≥ 1 px."""
            return [*super().check(), *found(
                *self.band_problems(),
                positive("shift_sigma_px", self.shift_sigma_px),
                positive("lost_sigma_px", self.lost_sigma_px),
                between("min_score", self.min_score, -1, 1),
                at_least("search_px", self.search_px, 1, integer=True),
                positive("wheel_max_step_px", self.wheel_max_step_px),
                at_least("rail_key_frames", self.rail_key_frames, 1, integer=True),
                between("rail_key_mask", self.rail_key_mask, 0, 0.95),
                between("rail_min_score", self.rail_min_score, -1, 1),
                at_least("rail_key_patience", self.rail_key_patience, 0, integer=True),
            )]

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        self.engine = RuleEngine(config)
        self.reset(Calibration(mm_per_px=1.0))

    def reset(self, calibration: Calibration) -> None:
        """Start a sequence: the filters start at its first finite detection, the keys at its first frame."""
        self.engine.reset(calibration.mm_per_px, calibration.fps)
        self.mm_per_px = calibration.mm_per_px
        self.x: np.ndarray | None = None
        self.variance = np.zeros(3)
        self.keys: list[KeyedBand | None] = [None, None]
        self.rail_key = self.new_rail_key()
        self.previous_image: np.ndarray | None = None

    def update(self, points: np.ndarray, t: float, frame: np.ndarray | None = None) -> TrackStep:
        """This frame's fused points, with the rule engine's verdict (or `corrected` where the images moved them)."""
        detection = np.asarray(points, dtype=np.float64).reshape(3, 2)
        gated, check = self.engine.step(detection.tolist(), t)
        out = np.array(gated, dtype=np.float64)
        image = None if frame is None else prepared(frame, self.config.blur_sigma_px)
        if self.x is None:
            if np.isfinite(detection).all():
                self.x = detection[:, 0].copy()
                self.variance[:] = detection_variance(self.config, RuleCheck(), self.mm_per_px)
                self.keys = [self.keyed(image, k) for k in range(2)]
                if self.rail_key is not None and image is not None:
                    self.grow_rail_key(image)
            self.previous_image = image
            return TrackStep(points=out.astype(np.float32), verdict=check.verdict, fired_rules=check.fired)
        wheel, rail = (self.shift(image, k) for k in range(2))
        if abs(wheel) > self.config.wheel_max_step_px:
            wheel = float("nan")
        motion = np.array([wheel, rail, rail])
        lost = ~np.isfinite(motion)
        registered = not lost.any()
        self.x = self.x + np.where(lost, 0.0, motion)
        self.variance += np.where(lost, self.config.lost_sigma_px**2, self.config.shift_sigma_px**2)
        gain = self.variance / (self.variance + detection_variance(self.config, check, self.mm_per_px))
        self.x += gain * (detection[:, 0] - self.x)
        self.variance *= 1.0 - gain
        self.previous_image = image
        out[:, 0] = self.x
        return frame_step(out, check, registered)

    def point_row(self, which: int) -> float:
        """The row of the wheel's (0) or the rail's (1) point in the rule engine's last output."""
        return self.engine.previous[which][1] if self.engine.previous is not None else 0.0

    def band(self, image: np.ndarray, which: int) -> Band:
        """The wheel's (0) or the rail head's (1) band about the current estimate."""
        assert self.x is not None
        return band_about(self.config, which, self.x, self.point_row(which), image.shape)

    def new_rail_key(self) -> StructureKey | None:
        """An empty median key for the rail head, where the config asks for one (rail_key_frames > 1)."""
        config = self.config
        return StructureKey(config.rail_key_frames, config.rail_key_mask, config.search_px) if config.rail_key_frames > 1 else None

    def rail_shift(self, image: np.ndarray) -> float:
        """The rail head's x-shift since the previous frame by its median key; NaN while the key is made or where it
        does not match (a key that fails rail_key_patience frames in a row is begun again)."""
        key = self.rail_key
        assert key is not None
        if not key.ready:
            self.grow_rail_key(image)
            return float("nan")
        found = key.match(image, self.rail_top())
        if found.score >= self.config.rail_min_score and abs(found.dx - round(key.dx)) < key.search - 0.5:
            step, key.dx, key.fails = found.dx - key.dx, found.dx, 0
            return step
        key.fails += 1
        if key.fails > self.config.rail_key_patience:
            self.rail_key = self.new_rail_key()
        return float("nan")

    def grow_rail_key(self, image: np.ndarray) -> None:
        """This frame's rail band added to the median key being made; a band that does not fit begins the key again."""
        assert self.rail_key is not None
        if not self.rail_key.add(image, self.band(image, 1), self.rail_top()):
            self.rail_key = self.new_rail_key()

    def rail_top(self) -> float:
        """The rail band's top row about the rail points' current row, unrounded."""
        return self.point_row(1) + self.config.rail_rows_px[0]

    def keyed(self, image: np.ndarray | None, which: int) -> KeyedBand | None:
        """A new key for a band at this frame (None without a frame)."""
        return None if image is None else KeyedBand(image, self.band(image, which))

    def shift(self, image: np.ndarray | None, which: int) -> float:
        """The band's x-shift since the previous frame, NaN where it cannot be registered; re-keys a band that lost its key."""
        if which == 1 and self.rail_key is not None:
            return float("nan") if image is None else self.rail_shift(image)
        key = self.keys[which]
        if image is None or key is None:
            self.keys[which] = self.keyed(image, which)
            return float("nan")
        search = self.config.search_px
        found_shift = band_shift(key.image, image, key.band, search)
        min_score = self.config.min_score
        if found_shift.score >= min_score and abs(found_shift.dx) < search - 0.5:
            step, key.last_dx = found_shift.dx - key.last_dx, found_shift.dx
            return step
        # the key no longer matches: the step from the previous frame, then this frame as the new key
        assert self.previous_image is not None
        recent = band_shift(self.previous_image, image, self.band(image, which), search)
        self.keys[which] = self.keyed(image, which)
        return recent.dx if recent.score >= min_score else float("nan")
