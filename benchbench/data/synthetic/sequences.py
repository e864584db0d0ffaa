"""The six named synthetic sequences (conditions of the paper's Tab. 4): plan, ground truth, frames."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from benchbench.core.camera import FPS
from benchbench.data.synthetic.crops import centred_box
from benchbench.data.synthetic.geometry import DEFAULT_WHEEL_POINT, reference_section_z, wheel_inner_face_x, wheel_point_offset
from benchbench.data.synthetic.params import SceneParams
from benchbench.data.synthetic.projection import frame_keypoints, lateral_mm_per_px
from benchbench.data.synthetic.render import render
from benchbench.data.synthetic.sampling import sample_scene
from benchbench.data.synthetic.scene import WEED_SETBACK_MM, Pose, Scene, Tuft, build_scene, tall_weed
from benchbench.data.synthetic.trajectory import (
    EXPOSURE_S, Interval, Motion, bounce, lateral_displacement, light_dip, smooth_noise, speed_profile,
)

CORNER_CASES: tuple[str, ...] = (
    "vegetation_occlusion", "wheel_bounce", "switch_zone", "platform_zone", "workshop_zone", "light_change",
)
ZONE_BACKGROUND = {"switch_zone": "switch", "platform_zone": "platform", "workshop_zone": "workshop"}


@dataclass(frozen=True)
class Condition:
    """What a named sequence is like: length in the paper, speed, direction, light, track, corner cases."""

    paper_frames: int
    speed_kmh: tuple[float, float]
    direction: int
    exposure: tuple[float, float]
    background: str
    corner_cases: tuple[str, ...]
    hunting_mm: float
    drift_mm: float


SEQUENCES: dict[str, Condition] = {
    # Lithuania: main line near Vilnius, about 20 km/h forward, slower backward, good light
    "Lithuania_forward_straight": Condition(4997, (17.0, 23.0), 1, (0.8, 1.4), "ballast_concrete",
                                            ("vegetation_occlusion", "light_change", "wheel_bounce"), 2.5, 1.5),
    "Lithuania_backward_straight": Condition(7996, (6.0, 12.0), -1, (0.8, 1.4), "ballast_concrete",
                                             ("vegetation_occlusion", "wheel_bounce"), 1.5, 1.0),
    # Italy, first test: workshop plant at 2–10 km/h, dark, complex backgrounds
    "Italy_curve": Condition(2586, (2.0, 10.0), 1, (0.25, 0.45), "ballast_wood",
                             ("workshop_zone", "wheel_bounce", "light_change"), 1.5, 5.0),
    "Italy_switch": Condition(492, (2.0, 8.0), 1, (0.25, 0.45), "ballast_wood", ("switch_zone",), 1.5, 3.0),
    "Italy_straight": Condition(4024, (2.0, 10.0), 1, (0.25, 0.45), "ballast_wood",
                                ("platform_zone", "workshop_zone", "vegetation_occlusion"), 1.5, 1.5),
    # Italy, validation test: regular service up to 100 km/h, improved light
    "Italy2_highspeed": Condition(14082, (60.0, 100.0), 1, (0.6, 1.1), "ballast_concrete",
                                  ("wheel_bounce", "vegetation_occlusion", "platform_zone", "switch_zone",
                                   "light_change"), 3.0, 2.0),
}


@dataclass
class SequencesSpec:
    """What fixes the synthetic sequences (and so their cache folder)."""

    names: list[str] = field(default_factory=lambda: list(SEQUENCES))
    length_scale: float = 0.1
    """Frames = paper's frame count × this (1.0: the paper's lengths)."""
    frames_limit: int = 0
    """Keep only the first N frames of each sequence (0: all), for quick looks and tests."""
    fps: float = FPS
    seed: int = 0
    mm_per_px_min: float = 0.6
    mm_per_px_max: float = 1.0
    format: str = "video"
    """video (mp4v) or png (one PNG per frame)."""
    wheel_point: str = DEFAULT_WHEEL_POINT
    """Where P_w lies on the wheel (geometry.WHEEL_POINTS); the frames do not depend on it."""

    def frames(self, name: str) -> int:
        """Number of frames of one named sequence."""
        count = max(2, int(round(SEQUENCES[name].paper_frames * self.length_scale)))
        return min(count, self.frames_limit) if self.frames_limit > 0 else count


def plan_intervals(rng: np.random.Generator, frames: int, labels: tuple[str, ...]) -> list[Interval]:
    """Non-overlapping corner-case intervals, one per label, each in its own part of the sequence."""
    slot = frames / max(1, len(labels))
    out = []
    for k, label in enumerate(labels):
        length = max(3, int(slot * rng.uniform(0.35, 0.7)))
        start = int(k * slot + rng.uniform(0.1, 0.9) * max(0.0, slot - length))
        out.append(Interval(label, start, min(frames, start + length)))
    return out


def _occluders(rng: np.random.Generator, track: np.ndarray, interval: Interval, section_z: float) -> list[Tuft]:
    """Tall weeds beside the gauge face, placed on the track so they pass the points during the interval."""
    seen = track[interval.start:interval.end]
    lo, hi = float(seen.min()), float(seen.max())
    count = max(3, int((hi - lo) / 160.0))
    return [tall_weed(rng, float(z)) for z in np.sort(rng.uniform(lo, hi, count)) + section_z - WEED_SETBACK_MM]


@dataclass
class SequencePlan:
    """Everything about one sequence before rendering: scene, motion, corner cases, ground truth."""

    name: str
    spec: SequencesSpec
    params: SceneParams
    motion: Motion
    intervals: list[Interval]
    occluders: list[Tuft]
    _scenes: dict[str, Scene] = field(default_factory=dict)

    @property
    def frames(self) -> int:
        """Number of frames."""
        return len(self.motion.time_s)

    def scene(self, background: str) -> Scene:
        """The scene with one background (same camera, wheel, rail and light), built once."""
        if background not in self._scenes:
            self._scenes[background] = build_scene(dataclasses.replace(self.params, background=background))
        return self._scenes[background]

    def corner_case(self, frame: int) -> str | None:
        """Label of the interval the frame lies in, else None."""
        return next((iv.label for iv in self.intervals if iv.start <= frame < iv.end), None)

    def background(self, frame: int) -> str:
        """The track bed of a frame: a zone's where the frame lies in one."""
        return ZONE_BACKGROUND.get(self.corner_case(frame) or "", self.params.background)

    def pose(self, frame: int, with_occluders: bool = True) -> Pose:
        """The pose of one frame."""
        m = self.motion
        track = float(m.track_mm[frame] - m.track_mm[0])
        occluders = []
        if with_occluders and self.corner_case(frame) == "vegetation_occlusion":
            for tuft in self.occluders:
                moved = tuft.blades.copy()
                moved[..., 2] -= track
                occluders.append(Tuft(moved, tuft.colour, tuft.width_mm))
        return Pose(
            wheel_dx=float(m.wheel_dx[frame]), wheel_dy=float(m.wheel_dy[frame]),
            camera_shift=tuple(float(v) for v in m.camera_shift[frame]),
            camera_tilt=tuple(float(v) for v in m.camera_tilt[frame]),
            track_mm=track, blur_mm=float(m.blur_mm[frame]), light=float(m.light[frame]), occluders=occluders,
        )

    def keypoints(self, frame: int, wheel_point: str | None = None) -> np.ndarray:
        """Exact P_w, P_r1, P_r2 (3, 2) in full-frame pixels, P_w where the spec (or `wheel_point`) puts it."""
        return frame_keypoints(self.scene(self.params.background), self.pose(frame, with_occluders=False),
                               wheel_point or self.spec.wheel_point)

    def render(self, frame: int) -> np.ndarray:
        """The full 1920×1080 RGB frame."""
        return render(self.scene(self.background(frame)), self.pose(frame))

    @cached_property
    def mm_per_px(self) -> float:
        """Lateral scale at P_r1 in the first frame."""
        return lateral_mm_per_px(self.scene(self.params.background), self.pose(0, with_occluders=False))

    @cached_property
    def roi_box(self) -> tuple[int, int, int, int]:
        """The sequence's RoI: 256×256 around the first frame's points (what calibration finds)."""
        cam = self.params.camera
        # around the flange tip's points whatever P_w is, so every choice of P_w crops the same images
        return centred_box(self.keypoints(0, DEFAULT_WHEEL_POINT), (cam.width, cam.height))

    def displacement_mm(self, frame: int) -> float:
        """True lateral displacement D = X(P_w) − X(P_r1) in mm."""
        wheel = self.params.wheel
        return wheel_inner_face_x(wheel) + wheel_point_offset(wheel, self.spec.wheel_point) + float(self.motion.wheel_dx[frame])

    def meta(self) -> dict[str, Any]:
        """The sequence's meta.json content."""
        speed = self.motion.speed_kmh
        fps = self.spec.fps
        return {
            "name": self.name, "frames": self.frames, "fps": fps,
            "width": self.params.camera.width, "height": self.params.camera.height,
            "mm_per_px": self.mm_per_px, "roi_box": list(self.roi_box),
            "speed_kmh": {"mean": float(speed.mean()), "min": float(speed.min()), "max": float(speed.max())},
            "direction": SEQUENCES[self.name].direction,
            "corner_cases": [
                {"label": iv.label, "start_frame": iv.start, "end_frame": iv.end,
                 "start_s": iv.start / fps, "end_s": iv.end / fps}
                for iv in self.intervals
            ],
            "scene": self.params.to_dict(),
        }


def plan_sequence(spec: SequencesSpec, name: str) -> SequencePlan:
    """The deterministic plan of one named sequence under a spec."""
    if name not in SEQUENCES:
        raise KeyError(f"unknown sequence {name!r}; known: {', '.join(SEQUENCES)}")
    cond = SEQUENCES[name]
    rng = np.random.default_rng([spec.seed, list(SEQUENCES).index(name), 7])
    params = sample_scene(rng, (spec.mm_per_px_min, spec.mm_per_px_max), (cond.background,))
    light = dataclasses.replace(params.light, exposure=float(rng.uniform(*cond.exposure)))
    params = dataclasses.replace(params, light=light)
    full = max(2, int(round(cond.paper_frames * spec.length_scale)))
    intervals_full = plan_intervals(rng, full, cond.corner_cases)
    frames = spec.frames(name)
    fps = spec.fps
    time_s = np.arange(frames) / fps
    speed = speed_profile(rng, frames, fps, cond.speed_kmh)
    track = cond.direction * np.cumsum(speed / 3.6 * 1000.0 / fps)
    # dx > 0 moves the flange towards the gauge face: it may close the gap to 0.3 mm or open it to the play
    clearance, play = params.wheel.clearance, params.wheel.play
    dx = lateral_displacement(rng, time_s, speed, fps, cond.hunting_mm, cond.drift_mm, (clearance - play, clearance - 0.3))
    vibration = np.clip(speed / 100.0, 0.05, 1.0)
    dy = smooth_noise(rng, frames, fps, 8.0, 0.15)
    shift = np.stack([smooth_noise(rng, frames, fps, 1.0, 0.6), smooth_noise(rng, frames, fps, 6.0, 0.8) * vibration,
                      smooth_noise(rng, frames, fps, 1.0, 0.5)], 1)
    tilt = np.stack([smooth_noise(rng, frames, fps, 12.0, 6e-4) * vibration for _ in range(3)], 1)
    light_gain = np.ones(frames)
    intervals = [Interval(iv.label, iv.start, min(iv.end, frames)) for iv in intervals_full if iv.start < frames]
    for iv in intervals:
        if iv.label == "wheel_bounce":
            at = iv.start + 1
            dy += bounce(frames, fps, at, rng.uniform(2.0, 4.0))
            shift[:, 1] -= bounce(frames, fps, at, rng.uniform(8.0, 15.0))
        elif iv.label == "light_change":
            light_gain *= light_dip(frames, fps, iv.start, iv.end, rng.choice([rng.uniform(0.3, 0.5), rng.uniform(1.6, 2.0)]))
    motion = Motion(time_s=time_s, speed_kmh=speed, track_mm=track, wheel_dx=dx, wheel_dy=dy, camera_shift=shift,
                    camera_tilt=tilt, light=light_gain, blur_mm=speed / 3.6 * 1000.0 * EXPOSURE_S)
    occluders = []
    section = reference_section_z(params.wheel)
    for iv in intervals:
        if iv.label == "vegetation_occlusion" and iv.end > iv.start:
            occluders += _occluders(rng, track - track[0], iv, section)
    return SequencePlan(name, spec, params, motion, intervals, occluders)
