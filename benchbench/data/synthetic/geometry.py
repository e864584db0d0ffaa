"""Shapes of the scene in world millimetres: rail cross-section, wheel profile, the three points."""

from __future__ import annotations

import numpy as np

from benchbench.data.synthetic.params import RailParams, WheelParams

REFERENCE_DEPTH_MM = 14.0
"""P_r1 lies on the gauge face this far below the top of the rail (EN 13848-1); P_r2 and P_w too."""

RAIL_HEIGHT_MM = 172.0
FOOT_WIDTH_MM = 150.0
WEB_THICKNESS_MM = 16.5
WHEEL_WIDTH_MM = 135.0
SLEEPER_SPACING_MM = 600.0
FLANGE_TIP_OFFSET_MM = 7.0
"""Lateral offset of the flange tip (largest radius) from the wheel's inner face; see wheel_profile."""
WHEEL_POINTS: dict[str, int] = {"flange_tip": 2, "inner_face": 0}
"""Where P_w may lie on the wheel, as the wheel_profile vertex it is: the flange tip (the paper's point),
or the corner of the inner face and the flange, on the steep side of the flange's outline."""
DEFAULT_WHEEL_POINT = "flange_tip"


def rail_profile(rail: RailParams) -> np.ndarray:
    """Closed cross-section (N, 2) of the rail, (X, Y) in mm, gauge face at X = 0, top at Y = 0.

    Vertices run from the gauge side of the head over the top to the field side and back under
    the foot; the sides of the head are vertical between 8 mm and the head depth.
    """
    w, hd, crown = rail.head_width, rail.head_depth, rail.crown
    m = w / 2.0
    half_web = WEB_THICKNESS_MM / 2.0
    half_foot = FOOT_WIDTH_MM / 2.0
    band_edges = [rail.band_centre - rail.band_width / 2, rail.band_centre + rail.band_width / 2]
    xs = np.unique(np.clip(np.concatenate([np.linspace(3.0, w - 3.0, 13), band_edges]), 3.0, w - 3.0))
    top = np.stack([xs, -crown * ((xs - m) / m) ** 2], axis=1)
    gauge_side = np.array([
        (m - half_foot, -RAIL_HEIGHT_MM), (m - half_foot, -RAIL_HEIGHT_MM + 11.5), (m - half_web, -142.0),
        (m - half_web, -hd - 14.0), (0.0, -hd), (0.0, -8.0), (0.8, -crown - 2.5),
    ])
    field_side = gauge_side[::-1].copy()
    field_side[:, 0] = w - field_side[:, 0]
    return np.concatenate([gauge_side, top, field_side]).astype(np.float64)


def wheel_profile(wheel: WheelParams) -> np.ndarray:
    """Wheel profile (N, 2): (lateral offset from the inner face, radius minus rolling radius), inner to outer.

    The flange flank is at offset `flange_thickness` 14 mm below the tread (rolling circle), so
    the lateral gap there to the rail's gauge face is the wheel's clearance.
    """
    h, t = wheel.flange_height, wheel.flange_thickness
    tread_start = t + 14.0
    return np.array([
        (0.0, h - 6.0), (2.5, h - 1.5), (FLANGE_TIP_OFFSET_MM, h), (12.0, h - 1.0), (t - 5.0, 24.0), (t, REFERENCE_DEPTH_MM),
        (t + 6.0, 4.0), (tread_start, 0.0), (WHEEL_WIDTH_MM - 5.0, -(WHEEL_WIDTH_MM - 5.0 - tread_start) / 40.0),
        (WHEEL_WIDTH_MM, -6.0),
    ])


def wheel_inner_face_x(wheel: WheelParams) -> float:
    """Lateral position X of the wheel's inner (back) face, on the gauge side of the rail."""
    return -(wheel.clearance + wheel.flange_thickness)


def reference_section_z(wheel: WheelParams) -> float:
    """Z of the cross-section of the points: where the flange tip passes 14 mm below the rolling circle.

    That is the rear end of the part of the flange below the top of the rail, the lowest point of
    the flange outline the camera sees; the contact cross-section itself is hidden by the wheel.
    """
    tip = wheel.radius + wheel.flange_height
    return -float(np.sqrt(tip**2 - (wheel.radius + REFERENCE_DEPTH_MM) ** 2))


def wheel_point_vertex(wheel: WheelParams, wheel_point: str = DEFAULT_WHEEL_POINT) -> tuple[float, float]:
    """P_w's wheel_profile vertex for one of WHEEL_POINTS: (lateral offset from the inner face, radius above rolling) mm."""
    offset, height = wheel_profile(wheel)[WHEEL_POINTS[wheel_point]]
    return float(offset), float(height)


def wheel_point_offset(wheel: WheelParams, wheel_point: str = DEFAULT_WHEEL_POINT) -> float:
    """Lateral offset (mm) of P_w from the wheel's inner face, for one of WHEEL_POINTS."""
    return wheel_point_vertex(wheel, wheel_point)[0]


def keypoints_3d(rail: RailParams, wheel: WheelParams, wheel_dx: float = 0.0, wheel_dy: float = 0.0,
                 wheel_point: str = DEFAULT_WHEEL_POINT) -> np.ndarray:
    """P_w, P_r1, P_r2 (3, 3) in world mm, in the cross-section at reference_section_z.

    P_r1: gauge face of the rail head, 14 mm below the top; P_r2: the field face at that height;
    P_w: the flange tip at the same height (or, by `wheel_point`, another vertex of the wheel profile
    in that section), fixed on the wheel, so it follows the wheel's lateral shift `wheel_dx` and its
    bounce `wheel_dy`.
    """
    y = -REFERENCE_DEPTH_MM
    z = reference_section_z(wheel)
    offset, height = wheel_point_vertex(wheel, wheel_point)
    # the section is where the flange tip is at y, so the tip's y is y itself (the circle's formula would
    # round it differently in the last bits); another vertex lies on its own circle through the section
    wheel_y = y if wheel_point == DEFAULT_WHEEL_POINT else wheel.radius - float(np.sqrt((wheel.radius + height) ** 2 - z**2))
    return np.array([
        (wheel_inner_face_x(wheel) + offset + wheel_dx, wheel_y + wheel_dy, z),
        (0.0, y, z),
        (rail.head_width, y, z),
    ])
