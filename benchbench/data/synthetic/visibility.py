"""Whether the camera sees the flange tip and the rail head corners past the wheel's own body."""

from __future__ import annotations

import numpy as np

from benchbench.data.synthetic.camera import Camera
from benchbench.data.synthetic.geometry import FLANGE_TIP_OFFSET_MM, WHEEL_WIDTH_MM, reference_section_z, wheel_inner_face_x, wheel_profile
from benchbench.data.synthetic.params import RailParams, WheelParams


def inside_wheel(points: np.ndarray, wheel: WheelParams, wheel_dx: float = 0.0, wheel_dy: float = 0.0) -> np.ndarray:
    """Which world points (N, 3) lie inside the wheel (a body of revolution about its axle)."""
    profile = wheel_profile(wheel)
    dx = points[:, 0] - (wheel_inner_face_x(wheel) + wheel_dx)
    radius = np.hypot(points[:, 1] - (wheel.radius + wheel_dy), points[:, 2])
    limit = wheel.radius + np.interp(dx, profile[:, 0], profile[:, 1])
    return (dx >= 0.0) & (dx <= WHEEL_WIDTH_MM) & (radius < limit)


def probe_points(rail: RailParams, wheel: WheelParams) -> np.ndarray:
    """Points that must be in view: just below the flange tip, and both top corners of the rail head."""
    z = reference_section_z(wheel)
    tip_x = wheel_inner_face_x(wheel) + FLANGE_TIP_OFFSET_MM
    return np.array([(tip_x, -17.0, z), (0.5, -rail.crown - 1.0, z), (rail.head_width - 0.5, -rail.crown - 1.0, z)])


def points_in_view(camera: Camera, rail: RailParams, wheel: WheelParams, margin: float = 40.0) -> bool:
    """True where no probe point is hidden by the wheel and all lie inside the frame with a margin."""
    probes = probe_points(rail, wheel)
    pixels = camera.project(probes)
    if camera.depth(probes).min() <= 0 or not (
        (pixels >= margin).all() and (pixels[:, 0] <= camera.width - margin).all() and (pixels[:, 1] <= camera.height - margin).all()
    ):
        return False
    steps = np.linspace(0.0, 0.995, 400)[:, None]
    for probe in probes:
        ray = camera.C + steps * (probe - camera.C)
        if inside_wheel(ray, wheel).any():
            return False
    return True
