"""A scene built from its parameters: camera, textures and the objects placed in the world."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import cv2
import numpy as np

from benchbench.data.synthetic.camera import Camera, build_camera
from benchbench.data.synthetic.geometry import keypoints_3d, rail_profile, wheel_inner_face_x
from benchbench.data.synthetic.params import TRACK_GAUGE_MM, SceneParams
from benchbench.data.synthetic.textures import GroundTexture, ground_texture

SLEEPER_TOP_Y = -182.0
WEED_SETBACK_MM = 90.0
"""Tall weeds rooted this far nearer the camera than the points' cross-section stand in front of them."""
NOISE_TILE = 256
NOISE_SCALE = 16.0
"""The stored sensor-noise tile is int16 with this many counts per standard deviation."""


@dataclass
class RailInstance:
    """One rail in the world: its cross-section placed at lateral x, turned by yaw (rad) about Y."""

    x: float
    yaw: float
    profile: np.ndarray
    z_from: float
    z_to: float
    worn_band: bool
    clips: bool


@dataclass
class Tuft:
    """A tuft of grass: blades as 3D polylines rooted on the ground (world mm, before scrolling)."""

    blades: np.ndarray
    """(B, 4, 3) world points of each blade, root first."""
    colour: tuple[int, int, int]
    width_mm: float


@dataclass
class Pose:
    """What changes from frame to frame: wheel and camera motion, track travelled, blur, light."""

    wheel_dx: float = 0.0
    """Lateral shift of the wheel (and, mostly, the camera) on the rail, mm."""
    wheel_dy: float = 0.0
    """Vertical shift of the wheel relative to the camera (bounce), mm."""
    camera_shift: tuple[float, float, float] = (0.0, 0.0, 0.0)
    camera_tilt: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Small rotations (rad) of the camera about its x, y, z axes (vibration)."""
    track_mm: float = 0.0
    """Distance travelled; the track bed moves by this much towards the camera."""
    blur_mm: float = 0.0
    """Length of the motion smear on the track bed during the exposure, mm."""
    light: float = 1.0
    """Multiplier on the exposure (light changes, tunnels, shadows of structures)."""
    occluders: list[Tuft] = field(default_factory=list)
    """Extra vegetation in front of the points (corner cases)."""


@dataclass
class Scene:
    """Everything static of one scene: parameters, camera, ground texture, rails, tufts, noise."""

    params: SceneParams
    camera: Camera
    texture: GroundTexture
    ground_y: float
    rails: list[RailInstance]
    tufts: list[Tuft]
    platform_x: float | None
    noise: np.ndarray
    grime: np.ndarray
    far_colour: tuple[int, int, int]
    _blurred: dict[int, np.ndarray] = field(default_factory=dict)

    def ground_image(self, blur_mm: float) -> np.ndarray:
        """The ground texture (two periods long) smeared along the track by blur_mm."""
        taps = max(1, int(round(blur_mm / self.texture.texel_mm)))
        if taps not in self._blurred:
            tex = self.texture.image
            if taps == 1:
                self._blurred[taps] = np.concatenate([tex, tex], axis=0)
            else:
                # the texture is periodic along the track: pad by wrapping so the smear has no seam
                pad = taps // 2 + 1
                wrapped = np.concatenate([tex[-pad:], tex, tex, tex[:pad]], axis=0)
                self._blurred[taps] = cv2.blur(wrapped, (1, taps))[pad:-pad]
            if len(self._blurred) > 8:
                self._blurred.pop(next(iter(self._blurred)))
        return self._blurred[taps]


def grow_blades(rng: np.random.Generator, root: np.ndarray, count: int, spread_mm: float,
                height_mm: tuple[float, float], lean: float) -> np.ndarray:
    """(count, 4, 3) world points of grass blades rooted around `root`, each bent by `lean` of its height."""
    roots = root + np.stack([rng.normal(0, spread_mm, count), np.zeros(count), rng.normal(0, spread_mm, count)], 1)
    height = rng.uniform(*height_mm, count)
    bend = rng.normal(0, lean, (count, 2)) * height[:, None]
    t = np.linspace(0, 1, 4)
    return roots[:, None, :] + np.stack([bend[:, 0:1] * t**2, height[:, None] * t, bend[:, 1:2] * t**2], axis=-1)


def tall_weed(rng: np.random.Generator, z: float) -> Tuft:
    """A tuft of tall weeds rooted beside the gauge face at track position `z` (mm), tall enough to cover the points."""
    blades = int(rng.integers(3, 8))
    root = np.array([rng.uniform(-110.0, 15.0), SLEEPER_TOP_Y, z])
    pts = grow_blades(rng, root, blades, 15.0, (190.0, 330.0), 0.25)
    colour = tuple(int(c) for c in rng.choice([(60, 110, 40), (85, 130, 50), (110, 120, 55)]))
    return Tuft(pts, colour, float(rng.uniform(2.0, 4.5)))


def _tufts(rng: np.random.Generator, count: int, x_range: tuple[float, float], z_range: tuple[float, float],
           ground_y: float, height: tuple[float, float]) -> list[Tuft]:
    """Random grass tufts rooted on the ground within the given ranges."""
    tufts = []
    for _ in range(count):
        base = np.array([rng.uniform(*x_range), ground_y, rng.uniform(*z_range)])
        pts = grow_blades(rng, base, int(rng.integers(5, 14)), 20.0, height, 0.35)
        green = rng.choice([(60, 110, 40), (85, 130, 50), (120, 125, 60), (140, 120, 70)])
        tufts.append(Tuft(pts, tuple(int(c) for c in green), float(rng.uniform(2.5, 6.0))))
    return tufts


def build_scene(params: SceneParams) -> Scene:
    """Derive camera, texture, rails and vegetation of a scene from its parameters (deterministic)."""
    rng = np.random.default_rng(params.seed)
    points = keypoints_3d(params.rail, params.wheel)
    camera = build_camera(params.camera, points[1])
    kind = params.background
    texture = ground_texture(kind, rng)
    ground_y = -25.0 if kind == "workshop" else SLEEPER_TOP_Y
    profile = rail_profile(params.rail)
    far_z = 9000.0
    near_z = params.camera.position[2] + 40.0
    rails = [
        RailInstance(0.0, 0.0, profile, near_z, far_z, True, kind not in ("workshop",)),
        RailInstance(-TRACK_GAUGE_MM - params.rail.head_width, 0.0, profile, near_z, far_z, True, kind not in ("workshop",)),
    ]
    if kind == "switch":
        # an open switch blade diverging on the gauge side (flangeway ≥ 60 mm at the wheel)
        x = -rng.uniform(130.0, 260.0) - params.rail.head_width
        rails.append(RailInstance(x, float(rng.uniform(-0.05, 0.05)), profile, near_z, far_z, False, False))
    elif kind == "crossing":
        # a check rail beside the gauge face: the flange runs in the flangeway between the two,
        # placed from the far end of the play so that it stays put when only the wheel moves
        far_face = wheel_inner_face_x(dataclasses.replace(params.wheel, clearance=params.wheel.play))
        x = far_face - rng.uniform(4.0, 16.0) - params.rail.head_width
        rails.append(RailInstance(x, float(rng.uniform(-0.02, 0.0)), profile, near_z, far_z, False, False))
        rails.append(RailInstance(params.rail.head_width + rng.uniform(200, 500), float(rng.uniform(0.03, 0.08)),
                                  profile, near_z, far_z, False, False))
    tuft_count = {"vegetation": int(rng.integers(25, 60))}.get(kind, int(rng.integers(0, 6)))
    tufts = _tufts(rng, tuft_count, (-600.0, 700.0), (-300.0, 3000.0), ground_y, (40.0, 260.0))
    platform_x = float(rng.uniform(450.0, 900.0)) if kind == "platform" else None
    noise = np.round(rng.standard_normal((NOISE_TILE, NOISE_TILE, 3)) * NOISE_SCALE).astype(np.int16)
    grime_small = rng.standard_normal((params.camera.height // 24, params.camera.width // 24)).astype(np.float32)
    grime = cv2.GaussianBlur(grime_small, (0, 0), 1.5)
    grime /= max(float(grime.std()), 1e-6)
    # the dark underside of the vehicle and the far track: a neutral, slightly warm grey
    grey = rng.uniform(22.0, 70.0)
    far = tuple(int(np.clip(grey * k, 0, 255)) for k in (1.0 + rng.uniform(0, 0.12), 1.0, 1.0 - rng.uniform(0, 0.12)))
    return Scene(params, camera, texture, ground_y, rails, tufts, platform_x, noise, grime, far)
