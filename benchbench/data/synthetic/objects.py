"""The scene's solid objects drawn by a Painter: rails, their fastenings, the wheel, a platform wall."""

from __future__ import annotations

import cv2
import numpy as np

from benchbench.data.synthetic.geometry import RAIL_HEIGHT_MM, SLEEPER_SPACING_MM, wheel_inner_face_x, wheel_profile
from benchbench.data.synthetic.painter import Painter
from benchbench.data.synthetic.raster import fill_fixed, fixed_polygons
from benchbench.data.synthetic.scene import Pose, RailInstance, Scene

CIRCLE = np.linspace(0.0, 2.0 * np.pi, 160, endpoint=False)
"""Angles of the points that stand for a circle of the wheel."""


def _rail_frame(rail: RailInstance) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors of a rail: across it (profile X) and along it."""
    along = np.array([np.sin(rail.yaw), 0.0, np.cos(rail.yaw)])
    across = np.array([np.cos(rail.yaw), 0.0, -np.sin(rail.yaw)])
    return across, along


def _rail_colours(scene: Scene, rail: RailInstance, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """Albedo and gloss of one face of a rail cross-section between profile points a and b."""
    params = scene.params.rail
    mid = (a + b) / 2
    rust = np.asarray(params.rust)
    if mid[1] > -3.5 - params.crown:
        lo, hi = params.band_centre - params.band_width / 2, params.band_centre + params.band_width / 2
        if rail.worn_band and lo - 0.01 <= mid[0] <= hi + 0.01:
            return np.asarray(params.band), 0.9
        return rust * 0.5 + np.asarray(params.band) * 0.35, 0.2
    if rail.worn_band and mid[0] < 1.0 and mid[1] > -12.0:
        return np.asarray(params.band) * 0.8, 0.5  # gauge corner polished by flanges
    return rust * (0.85 if mid[1] > -params.head_depth else 0.7), 0.05


def draw_rail(p: Painter, rail: RailInstance, ground_y: float) -> None:
    """A rail as its extruded cross-section: visible faces, far to near; faces below ground cut off."""
    across, along = _rail_frame(rail)
    origin = np.array([rail.x, 0.0, 0.0])
    up = np.array([0.0, 1.0, 0.0])
    a = rail.profile.copy()
    b = np.roll(rail.profile, -1, axis=0)
    keep = ~((a[:, 1] < ground_y) & (b[:, 1] < ground_y))
    a, b = a[keep], b[keep]
    for q, r in ((a, b), (b, a)):
        below = q[:, 1] < ground_y
        ratio = (r[below, 1] - ground_y) / (r[below, 1] - q[below, 1])
        q[below] = r[below] + (q[below] - r[below]) * ratio[:, None]
    t = b - a
    normals = -t[:, 1:2] * across + t[:, 0:1] * up
    mids = origin + (a[:, 0:1] + b[:, 0:1]) / 2 * across + (a[:, 1:2] + b[:, 1:2]) / 2 * up
    # a face is seen where it turns towards the camera at the wheel's cross-section
    seen = np.sum(normals * (p.camera.C - mids), axis=1) > 0
    dist = np.linalg.norm((p.camera.C - mids)[:, :2], axis=1)
    order = [i for i in np.argsort(-dist, kind="stable") if seen[i]]
    if not order:
        return
    albedo, gloss = zip(*(_rail_colours(p.scene, rail, a[i], b[i]) for i in order))
    colours = p.colours(np.asarray(albedo), normals[order], mids[order] + along * 300.0, np.asarray(gloss))
    pa = origin + a[order, 0:1] * across + a[order, 1:2] * up
    pb = origin + b[order, 0:1] * across + b[order, 1:2] * up
    quads = np.stack([pa + rail.z_from * along, pb + rail.z_from * along, pb + rail.z_to * along, pa + rail.z_to * along], 1)
    flat = quads.reshape(-1, 3)
    in_front = (p.camera.depth(flat).reshape(-1, 4) >= 30.0).all(axis=1)
    # faces are drawn one by one (nearer over farther), but shrunk all at once
    front = np.flatnonzero(in_front)
    fixed = dict(zip(front, fixed_polygons(p.pixels(flat).reshape(-1, 4, 2)[front], p.canvas.shape)))
    for k, colour in enumerate(colours):
        if not in_front[k]:
            p.polygon(quads[k], tuple(float(c) for c in colour))
        elif fixed[k] is not None:
            fill_fixed(p.canvas, [fixed[k]], tuple(float(c) for c in colour))


def draw_fastenings(p: Painter, rail: RailInstance, pose: Pose, gauge_side: bool, z_max: float = 4500.0) -> None:
    """Clips holding the rail foot on each sleeper (on one side of the web), scrolled with the track."""
    phase = p.scene.texture.sleeper_phase
    if phase is None or not rail.clips:
        return
    across, along = _rail_frame(rail)
    up = np.array([0.0, 1.0, 0.0])
    m = p.scene.params.rail.head_width / 2
    x_lo, x_hi = (m - 75.0 - 30.0, m - 75.0 + 28.0) if gauge_side else (m + 75.0 - 28.0, m + 75.0 + 30.0)
    y_lo, y_hi = -RAIL_HEIGHT_MM + 8.0, -RAIL_HEIGHT_MM + 40.0
    side_x = x_lo if gauge_side else x_hi
    base = np.array([rail.x, 0.0, 0.0])
    albedo = np.array([0.16, 0.15, 0.14]) if gauge_side else np.array([0.2, 0.17, 0.12])
    here = base + along * 500.0
    colours = (
        p.colour(albedo, -across if gauge_side else across, here),
        p.colour(albedo, -along, here),
        p.colour(albedo * 1.2, up, here, 0.15),
    )
    # corners of one clip relative to its z: side face, front face, top face
    unit = np.array([
        [(side_x, y_lo, 0), (side_x, y_lo, 1), (side_x, y_hi, 1), (side_x, y_hi, 0)],
        [(x_lo, y_lo, 0), (x_hi, y_lo, 0), (x_hi, y_hi, 0), (x_lo, y_hi, 0)],
        [(x_lo, y_hi, 0), (x_hi, y_hi, 0), (x_hi, y_hi, 1), (x_lo, y_hi, 1)],
    ], dtype=np.float64)
    length = 70.0 + pose.blur_mm
    first = (phase - pose.track_mm) % SLEEPER_SPACING_MM - SLEEPER_SPACING_MM
    zs = np.arange(first, min(rail.z_to, z_max), SLEEPER_SPACING_MM) - 35.0
    zs = zs[zs > rail.z_from]
    if len(zs) == 0:
        return
    local = unit[None].repeat(len(zs), 0)
    local[..., 2] = zs[:, None, None] + local[..., 2] * length
    world = base + local[..., 0:1] * across + local[..., 1:2] * up + local[..., 2:3] * along
    flat = world.reshape(-1, 3)
    keep = (p.camera.depth(flat).reshape(len(zs), -1) > 50.0).all(axis=1)
    px = p.pixels(flat).reshape(len(zs), 3, 4, 2)[keep]
    for face in range(3):
        p.fill(px[:, face], colours[face])


def draw_wheel(p: Painter, pose: Pose) -> None:
    """The wheel as a body of revolution: tread and flange frustums outer to inner, then its inner face."""
    wheel = p.scene.params.wheel
    xb = wheel_inner_face_x(wheel) + pose.wheel_dx
    cy = wheel.radius + pose.wheel_dy
    profile = wheel_profile(wheel)
    toward = np.array([0.0, -0.6, -0.8])  # the rim faces the camera low and behind the axle
    # circles of the profile, then of the inner face's rim, web and hub, projected in one go
    circles = np.concatenate([profile, [(0.0, profile[0][1]), (-3.0, -wheel.rim_ring), (-12.0, -wheel.radius * 0.62)]])
    radius = wheel.radius + circles[:, 1:2]
    rings = np.stack([
        np.broadcast_to(xb + circles[:, 0:1], radius.shape * np.array([1, len(CIRCLE)])),
        cy - radius * np.cos(CIRCLE), radius * np.sin(CIRCLE),
    ], axis=-1)
    flat = rings.reshape(-1, 3)
    front = (p.camera.depth(flat) > 30.0).reshape(rings.shape[:2])
    pixels = p.pixels(flat).reshape(rings.shape[0], rings.shape[1], 2)

    def fill(indices: list[int], colour: np.ndarray) -> None:
        points = np.concatenate([pixels[i][front[i]] for i in indices])
        if len(points) >= 3:
            hull = cv2.convexHull(points.astype(np.float32))[:, 0].astype(np.float64)
            p.fill([hull], tuple(float(c) for c in colour))

    tread_start = wheel.flange_thickness + 14.0
    segments = list(range(len(profile) - 2, -1, -1))
    albedo, gloss, normals = [], [], []
    for i in segments:
        (x0, r0), (x1, r1) = profile[i], profile[i + 1]
        normals.append(np.array([-(r1 - r0), 0.0, 0.0]) + (x1 - x0) * toward)
        mid_x = (x0 + x1) / 2
        if tread_start <= mid_x <= tread_start + 70.0:
            albedo.append(np.asarray(wheel.tread)), gloss.append(0.8)
        elif mid_x < tread_start:
            albedo.append(np.asarray(wheel.steel) * 1.15), gloss.append(0.3)
        else:
            albedo.append(np.asarray(wheel.steel) * 0.9), gloss.append(0.1)
    rust = np.array([0.33, 0.2, 0.12])
    face = np.asarray(wheel.steel) * (1 - 0.6 * wheel.face_rust) + rust * 0.6 * wheel.face_rust
    albedo += [face, face * 0.8, face * 0.65]
    gloss += [0.1, 0.05, 0.0]
    normals += [np.array([-1.0, 0.0, 0.0])] * 3
    mids = [xb + (profile[i][0] + profile[i + 1][0]) / 2 for i in segments] + [xb] * 3
    points = np.stack([np.array([x, cy - wheel.radius, -wheel.radius * 0.3]) for x in mids])
    colours = p.colours(np.asarray(albedo), np.asarray(normals), points, np.asarray(gloss))
    for k, i in enumerate(segments):
        fill([i, i + 1], colours[k])
    for k in range(3):
        fill([len(profile) + k], colours[len(segments) + k])


def draw_platform(p: Painter, x: float, ground_y: float) -> None:
    """A platform wall beside the track on the field side, with its lighter coping and edge line."""
    face = np.array([-1.0, 0.0, 0.0])
    z0, z1 = -1500.0, 9000.0
    wall = np.array([[x, ground_y - 50, z0], [x, 640.0, z0], [x, 640.0, z1], [x, ground_y - 50, z1]])
    p.polygon(wall, p.colour(np.array([0.55, 0.53, 0.5]), face, wall[0] + np.array([0, 0, 1500.0])))
    coping = np.array([[x - 60, 640.0, z0], [x - 60, 760.0, z0], [x - 60, 760.0, z1], [x - 60, 640.0, z1]])
    p.polygon(coping, p.colour(np.array([0.75, 0.74, 0.7]), face, coping[0] + np.array([0, 0, 1500.0])))
    line = np.array([[x - 61, 700.0, z0], [x - 61, 740.0, z0], [x - 61, 740.0, z1], [x - 61, 700.0, z1]])
    p.polygon(line, p.colour(np.array([0.85, 0.75, 0.15]), face, line[0] + np.array([0, 0, 1500.0])))
