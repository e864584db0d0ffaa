"""Scene parameters of the wheel–rail scene and their random sampling.

World frame (mm): X lateral, positive towards the field side; Y up, 0 at the top of the rail;
Z along the track, away from the camera. The gauge face of the observed rail is X = 0.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

BACKGROUNDS: tuple[str, ...] = (
    "ballast_concrete", "ballast_wood", "vegetation", "switch", "crossing", "platform", "workshop", "slab",
)
"""Kinds of track bed behind the wheel and the rail."""
TRACK_GAUGE_MM = 1435.0
"""Standard gauge, between the gauge faces 14 mm below the top of the rails."""
BACK_TO_BACK_MM = (1357.0, 1363.0)
"""Distance between the inner faces of a wheelset's wheels (in-service limits, EN 15313)."""
FLANGE_THICKNESS_MM = (22.0, 33.0)
"""Flange thickness 14 mm below the rolling circle, from the worn limit to a new flange."""


@dataclass
class CameraParams:
    """Camera pose and intrinsics: where it sits on the bogie frame and where it looks."""

    position: tuple[float, float, float]
    target: tuple[float, float, float]
    roll_deg: float
    target_px: tuple[float, float]
    """Where in the full frame the target point appears (the RoI is not always centred)."""
    mm_per_px: float
    """Scale at the keypoints' depth; fixes the focal length."""
    width: int = 1920
    height: int = 1080


@dataclass
class RailParams:
    """Observed rail: head width (wear within tolerance), depth, colours of its faces."""

    head_width: float
    head_depth: float
    crown: float
    band_centre: float
    band_width: float
    rust: tuple[float, float, float]
    band: tuple[float, float, float]


@dataclass
class WheelParams:
    """Wheel: radius, flange height and thickness (wear), clearance to the rail, colours."""

    radius: float
    flange_height: float
    flange_thickness: float
    clearance: float
    """Lateral gap between flange flank and rail gauge face 14 mm below the top of the rail."""
    play: float
    """Largest clearance the wheelset allows: the gauge less back-to-back distance and both flanges."""
    steel: tuple[float, float, float]
    tread: tuple[float, float, float]
    face_rust: float
    rim_ring: float


@dataclass
class LightParams:
    """Exposure from dark to bright, LED ring light, sun, shadows, colour cast, noise, blur."""

    exposure: float
    led: float
    led_sigma: float
    sun: tuple[float, float, float]
    shadow_line: tuple[float, float, float]
    """Half-plane a·x + b·y + c > 0 (full-frame pixels) in shadow."""
    shadow_depth: float
    tint: tuple[float, float, float]
    noise: float
    blur: float


@dataclass
class SceneParams:
    """Everything that fixes one rendered scene; the same params always give the same pixels."""

    seed: int
    background: str
    camera: CameraParams
    rail: RailParams
    wheel: WheelParams
    light: LightParams
    extras: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict of all parameters."""
        return asdict(self)


def _colour(rng: np.random.Generator, base: tuple[float, float, float], spread: float) -> tuple[float, float, float]:
    """A colour near `base` (0..1 RGB), varied by up to `spread` per channel plus a common brightness."""
    common = rng.uniform(-spread, spread)
    values = np.clip(np.asarray(base) + common + rng.uniform(-spread / 2, spread / 2, 3), 0.0, 1.0)
    return tuple(float(v) for v in values)


def sample_camera(
    rng: np.random.Generator, mm_per_px_range: tuple[float, float], size: tuple[int, int] = (1920, 1080)
) -> CameraParams:
    """A camera on the bogie frame behind the wheel, on the gauge side, looking down at the contact."""
    position = (rng.uniform(-160.0, 40.0), rng.uniform(90.0, 240.0), rng.uniform(-950.0, -600.0))
    target = (rng.uniform(-10.0, 60.0), rng.uniform(-60.0, 0.0), rng.uniform(-60.0, 40.0))
    width, height = size
    target_px = (rng.uniform(0.3, 0.7) * width, rng.uniform(0.35, 0.72) * height)
    return CameraParams(
        position=tuple(float(v) for v in position),
        target=tuple(float(v) for v in target),
        roll_deg=float(rng.normal(0.0, 3.0)),
        target_px=(float(target_px[0]), float(target_px[1])),
        mm_per_px=float(rng.uniform(*mm_per_px_range)),
        width=width,
        height=height,
    )


def sample_rail(rng: np.random.Generator) -> RailParams:
    """A rail with a worn head (width within tolerance) and a polished running band."""
    head_width = rng.uniform(66.0, 72.5)
    band_width = rng.uniform(0.25, 0.55) * head_width
    return RailParams(
        head_width=float(head_width),
        head_depth=float(rng.uniform(34.0, 42.0)),
        crown=float(rng.uniform(0.5, 2.5)),
        band_centre=float(rng.uniform(0.35, 0.6) * head_width),
        band_width=float(band_width),
        rust=_colour(rng, (0.36, 0.24, 0.16), 0.08),
        band=_colour(rng, (0.78, 0.78, 0.80), 0.12),
    )


def sample_wheel(rng: np.random.Generator, clearance: float | None = None) -> WheelParams:
    """A worn wheel anywhere in its lateral play on the rail (at `clearance` if given).

    The lateral position is drawn on its own, uniformly from the flange against the gauge face to
    the far end of the play, so that nothing else in the picture predicts the displacement D.
    """
    radius = float(rng.uniform(420.0, 500.0))
    flange_height = float(rng.uniform(26.0, 34.0))
    thickness = float(rng.uniform(*FLANGE_THICKNESS_MM))
    other_thickness = float(rng.uniform(*FLANGE_THICKNESS_MM))
    play = TRACK_GAUGE_MM - float(rng.uniform(*BACK_TO_BACK_MM)) - thickness - other_thickness
    # both draws always happen, so a given clearance leaves the rest of the scene unchanged
    drawn = float(rng.uniform(0.0, play))
    return WheelParams(
        radius=radius,
        flange_height=flange_height,
        flange_thickness=thickness,
        clearance=drawn if clearance is None else float(clearance),
        play=play,
        steel=_colour(rng, (0.20, 0.19, 0.18), 0.07),
        tread=_colour(rng, (0.45, 0.45, 0.47), 0.12),
        face_rust=float(rng.uniform(0.0, 1.0)),
        rim_ring=float(rng.uniform(90.0, 150.0)),
    )


def sample_light(rng: np.random.Generator, size: tuple[int, int] = (1920, 1080)) -> LightParams:
    """Light from dark (first Italian test) to bright, with LED, sun direction and a shadow edge."""
    width, height = size
    # about one scene in six is as dark as the first Italian test
    low, high = (0.25, 0.42) if rng.random() < 0.17 else (0.42, 1.8)
    exposure = float(np.exp(rng.uniform(np.log(low), np.log(high))))
    angle = rng.uniform(0, 2 * np.pi)
    a, b = np.cos(angle), np.sin(angle)
    # the shadow edge passes through a random point of the frame, so it can fall anywhere
    px, py = rng.uniform(0, width), rng.uniform(0, height)
    shadow = (float(a), float(b), float(-(a * px + b * py))) if rng.random() < 0.55 else (0.0, 0.0, -1.0)
    sun = rng.normal(size=3)
    sun[1] = abs(sun[1]) + 0.5
    sun /= np.linalg.norm(sun)
    return LightParams(
        exposure=exposure,
        # the LED ring is what lights the dark scenes
        led=float(rng.uniform(0.9, 1.8) if exposure < 0.42 else (rng.uniform(0.0, 0.9) if rng.random() < 0.6 else 0.0)),
        led_sigma=float(rng.uniform(0.25, 0.6) * width),
        sun=tuple(float(v) for v in sun),
        shadow_line=shadow,
        shadow_depth=float(rng.uniform(0.3, 0.7)),
        tint=_colour(rng, (1.0, 0.97, 0.92), 0.06),
        noise=float(rng.uniform(1.0, 5.0)),
        blur=float(rng.uniform(0.0, 1.3)),
    )
