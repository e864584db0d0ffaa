"""Rendering a window of a scene's full frame: track bed, rails, wheel, vegetation, then light.

Any window (x, y, w, h) of the 1920×1080 frame can be rendered on its own and gives the same
picture as that part of the full frame (up to sensor noise at its edges), so RoI crops cost a
crop's pixels, not a full frame's.
"""

from __future__ import annotations

import cv2
import numpy as np

from benchbench.data.synthetic.camera import Camera, clip_near
from benchbench.data.synthetic.geometry import (
    DEFAULT_WHEEL_POINT, RAIL_HEIGHT_MM, SLEEPER_SPACING_MM, keypoints_3d, wheel_inner_face_x, wheel_profile,
)
from benchbench.data.synthetic.scene import NOISE_SCALE, Pose, RailInstance, Scene, Tuft

Window = tuple[int, int, int, int]
SHIFT = 4
SCALE = float(1 << SHIFT)
SUPERSAMPLE = 2
"""Shapes are drawn at this many sub-pixels per pixel and averaged down (INTER_AREA)."""
AA_SPREAD = 0.7
"""How far (sub-pixels) cv2's anti-aliased fill reaches outside a polygon; shapes are drawn
shrunk by it, so that an edge's 50% crossing lies on the geometry to within a few hundredths
of a pixel (tests/test_data_render_edges.py)."""
MAX_MITER = 4.0
OFF_CANVAS = 16.0
"""Sub-pixels beyond the canvas edge past which a polygon draws nothing on it (fixed_polygons)."""
FIELD_STEP = 8
"""Pixels per sample of the smooth fields (light, fog) before they are upsampled."""
CIRCLE = np.linspace(0.0, 2.0 * np.pi, 160, endpoint=False)


def _rotation(tilt: tuple[float, float, float]) -> np.ndarray:
    """Rotation matrix of small angles about the camera x, y, z axes."""
    return cv2.Rodrigues(np.asarray(tilt, dtype=np.float64))[0]


def pose_camera(scene: Scene, pose: Pose) -> Camera:
    """The scene's camera moved by the pose: it rides with the wheel, plus vibration."""
    base = scene.camera
    shift = np.asarray(pose.camera_shift, dtype=np.float64) + np.array([pose.wheel_dx, 0.0, 0.0])
    return Camera(K=base.K, R=_rotation(pose.camera_tilt) @ base.R, C=base.C + shift, width=base.width, height=base.height)


def frame_keypoints(scene: Scene, pose: Pose | None = None, wheel_point: str = DEFAULT_WHEEL_POINT) -> np.ndarray:
    """Exact P_w, P_r1, P_r2 (3, 2) float32 in full-frame pixels for a pose."""
    pose = pose or Pose()
    points = keypoints_3d(scene.params.rail, scene.params.wheel, pose.wheel_dx, pose.wheel_dy, wheel_point)
    return pose_camera(scene, pose).project(points).astype(np.float32)


def lateral_mm_per_px(scene: Scene, pose: Pose | None = None) -> float:
    """Millimetres per pixel along the track's lateral axis at P_r1: the scale for D in the full frame.

    It differs a little from depth / focal where the camera looks at the points obliquely. Rounded to
    float32, as the keypoints are: the last bits of a float64 projection differ between the BLAS
    kernels of different CPUs (OpenBLAS's Haswell and SkylakeX ones), and the labels may not.
    """
    pose = pose or Pose()
    p = scene.params
    points = keypoints_3d(p.rail, p.wheel, pose.wheel_dx, pose.wheel_dy)[1]
    step = np.array([[0.5, 0.0, 0.0]])
    x = pose_camera(scene, pose).project(np.concatenate([points - step, points + step]))[:, 0]
    return float(np.float32(1.0 / abs(x[1] - x[0])))


def _area(polygons: np.ndarray) -> np.ndarray:
    """Signed areas (M,) of polygons (M, N, 2) by the shoelace formula."""
    nxt = np.concatenate([polygons[:, 1:], polygons[:, :1]], axis=1)
    return 0.5 * np.sum(polygons[..., 0] * nxt[..., 1] - nxt[..., 0] * polygons[..., 1], axis=1)


def shrink_polygons(polygons: np.ndarray, distance: float) -> np.ndarray:
    """Simple polygons (M, N, 2) with every edge moved `distance` inwards; each returned as is if too thin.

    Each comes out as it would alone: the arithmetic is elementwise and the sums run along each
    polygon, so shrinking a batch does not change a bit of any result (tests/test_data_render_edges.py).
    """
    pts = np.asarray(polygons, dtype=np.float64)
    area = _area(pts)
    edges = np.concatenate([pts[:, 1:], pts[:, :1]], axis=1) - pts
    length = np.linalg.norm(edges, axis=2, keepdims=True)
    flat = (np.abs(area) < 1e-9) | (length[..., 0] < 1e-12).any(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):  # flat polygons divide by 0; they are kept as they are
        # the inward normal is the edge turned towards the interior, which depends on the winding
        normals = np.stack([-edges[..., 1], edges[..., 0]], axis=2) / length * np.sign(area)[:, None, None]
        before = np.concatenate([normals[:, -1:], normals[:, :-1]], axis=1)
        miter = (before + normals) / np.maximum(1.0 + np.sum(before * normals, axis=2), 1.0 / MAX_MITER)[..., None]
        out = pts + distance * miter
        shrunk = _area(out)
    out[flat] = pts[flat]
    # a shape thinner than twice the distance would turn inside out: shrink it less
    thin = ~flat & ~((shrunk * area > 0) & (np.abs(shrunk) < np.abs(area)))
    if thin.any():
        out[thin] = shrink_polygons(pts[thin], distance / 2) if distance > AA_SPREAD / 8 else pts[thin]
    return out


def to_subpixels(pixels: np.ndarray) -> np.ndarray:
    """Window pixel coordinates (N, 2) in supersampled canvas sub-pixels; pixel centres stay at integers."""
    return (np.clip(np.asarray(pixels, dtype=np.float64), -1e6, 1e6) + 0.5) * SUPERSAMPLE - 0.5


def supersampled(image: np.ndarray) -> np.ndarray:
    """An H×W image as the (H·S)×(W·S) canvas that shapes are drawn on, each pixel repeated."""
    size = (image.shape[1] * SUPERSAMPLE, image.shape[0] * SUPERSAMPLE)
    return cv2.resize(image, size, interpolation=cv2.INTER_NEAREST)


def downsampled(canvas: np.ndarray) -> np.ndarray:
    """A supersampled canvas averaged back to pixels: each pixel the mean of its sub-pixels."""
    size = (canvas.shape[1] // SUPERSAMPLE, canvas.shape[0] // SUPERSAMPLE)
    return cv2.resize(canvas, size, interpolation=cv2.INTER_AREA)


def fixed_polygons(polygons: np.ndarray, shape: tuple[int, ...]) -> list[np.ndarray | None]:
    """Polygons (M, N, 2) in canvas sub-pixels shrunk and in cv2 fixed point, as fill_exact draws them; None off the canvas.

    One off the canvas changes no pixel of it, even drawn in one call with others: it adds an even
    number of edge crossings beside the canvas to each row, so the fill inside stays the same.
    Shrinking moves a point at most AA_SPREAD · 2√2 and the anti-aliased edge reaches about one
    sub-pixel further, so OFF_CANVAS leaves ample room; a crop skips most of the scene this way.
    """
    pts = np.asarray(polygons, dtype=np.float64)
    lo, hi = pts.min(axis=1), pts.max(axis=1)
    size = np.array([shape[1] - 1, shape[0] - 1], dtype=np.float64)
    reach = ((hi >= -OFF_CANVAS) & (lo <= size + OFF_CANVAS)).all(axis=1)
    fixed: list[np.ndarray | None] = [None] * len(pts)
    if reach.any():
        shrunk = np.round(shrink_polygons(pts[reach], AA_SPREAD) * SCALE).astype(np.int32)
        for k, q in zip(np.flatnonzero(reach), shrunk):
            fixed[k] = q
    return fixed


def fill_exact(canvas: np.ndarray, polygons: np.ndarray | list[np.ndarray], colour: tuple) -> None:
    """Fill polygons ((M, N, 2), or a list of (N, 2)) in canvas sub-pixels anti-aliased, edges where the geometry puts them."""
    groups = [polygons] if isinstance(polygons, np.ndarray) else [np.asarray(q, dtype=np.float64)[None] for q in polygons]
    fixed = [q for group in groups for q in fixed_polygons(group, canvas.shape) if q is not None]
    if fixed:
        cv2.fillPoly(canvas, fixed, colour, cv2.LINE_AA, SHIFT)


class Painter:
    """Draws shaded world polygons into one window of the frame, on a supersampled canvas."""

    def __init__(self, scene: Scene, camera: Camera, window: Window, canvas: np.ndarray) -> None:
        self.scene, self.camera, self.canvas = scene, camera, canvas
        self.offset = np.array(window[:2], dtype=np.float64)
        light = scene.params.light
        self.sun = np.asarray(light.sun)

    def shade(self, albedo: np.ndarray | tuple, normal: np.ndarray, point: np.ndarray, gloss: float = 0.0) -> tuple:
        """Colour (0..255) of a surface: ambient, sun and the camera's LED, plus a glint for polished steel."""
        n = normal / (np.linalg.norm(normal) + 1e-12)
        view = self.camera.C - point
        view /= np.linalg.norm(view) + 1e-12
        diffuse = 0.45 + 0.45 * max(0.0, float(n @ self.sun)) + 0.35 * max(0.0, float(n @ view))
        half = self.sun + view
        half /= np.linalg.norm(half) + 1e-12
        glint = gloss * max(0.0, float(n @ half)) ** 12
        rgb = np.clip((np.asarray(albedo) * diffuse + glint) * 255.0, 0, 255)
        return tuple(float(c) for c in rgb)

    def _pixels(self, points: np.ndarray) -> np.ndarray:
        """Canvas sub-pixel coordinates (float) of world points; pixel centres stay at integers."""
        return to_subpixels(self.camera.project(points) - self.offset)

    def fill(self, polygons: np.ndarray | list[np.ndarray], colour: tuple) -> None:
        """Fill polygons ((M, N, 2), or a list of (N, 2)) in canvas sub-pixels with one colour."""
        fill_exact(self.canvas, polygons, colour)

    def polygon(self, points: np.ndarray, colour: tuple) -> None:
        """Fill a planar world polygon, clipped to the part in front of the camera."""
        clipped = clip_near(points, self.camera)
        if len(clipped) >= 3:
            self.fill([self._pixels(clipped)], colour)

    def blades(self, tufts: list[Tuft], track_mm: float, span: tuple[float, float]) -> None:
        """Draw grass blades, scrolled along the track by track_mm (wrapping over span)."""
        for tuft in tufts:
            pts = tuft.blades.copy()
            length = span[1] - span[0]
            pts[..., 2] = (pts[..., 2] - track_mm - span[0]) % length + span[0]
            pts[..., 2] += tuft.blades[..., 2] - tuft.blades[:, :1, 2]  # keep each blade's own lean
            flat = pts.reshape(-1, 3)
            depth = self.camera.depth(flat).reshape(pts.shape[:2])
            if np.any(depth[:, 0] < 60.0):
                continue
            px = np.round(self._pixels(flat) * SCALE).astype(np.int32).reshape(pts.shape[0], pts.shape[1], 2)
            width_px = self.camera.focal * tuft.width_mm / float(depth[:, 0].mean())
            thickness = max(1, int(round(width_px * SUPERSAMPLE)))
            colour = self.shade(np.asarray(tuft.colour) / 255.0, np.array([0.0, 1.0, -0.3]), flat[0])
            cv2.polylines(self.canvas, list(px), False, colour, thickness, cv2.LINE_AA, SHIFT)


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


def shade_many(p: Painter, albedo: np.ndarray, normals: np.ndarray, points: np.ndarray, gloss: np.ndarray) -> np.ndarray:
    """Painter.shade for many surfaces at once: (N, 3) colours 0..255."""
    n = normals / (np.linalg.norm(normals, axis=1, keepdims=True) + 1e-12)
    view = p.camera.C - points
    view /= np.linalg.norm(view, axis=1, keepdims=True) + 1e-12
    diffuse = 0.45 + 0.45 * np.maximum(0.0, n @ p.sun) + 0.35 * np.maximum(0.0, np.sum(n * view, axis=1))
    half = p.sun + view
    half /= np.linalg.norm(half, axis=1, keepdims=True) + 1e-12
    glint = gloss * np.maximum(0.0, np.sum(n * half, axis=1)) ** 12
    return np.clip((albedo * diffuse[:, None] + glint[:, None]) * 255.0, 0, 255)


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
    colours = shade_many(p, np.asarray(albedo), normals[order], mids[order] + along * 300.0, np.asarray(gloss))
    pa = origin + a[order, 0:1] * across + a[order, 1:2] * up
    pb = origin + b[order, 0:1] * across + b[order, 1:2] * up
    quads = np.stack([pa + rail.z_from * along, pb + rail.z_from * along, pb + rail.z_to * along, pa + rail.z_to * along], 1)
    flat = quads.reshape(-1, 3)
    in_front = (p.camera.depth(flat).reshape(-1, 4) >= 30.0).all(axis=1)
    # faces are drawn one by one (nearer over farther), but shrunk all at once
    front = np.flatnonzero(in_front)
    fixed = dict(zip(front, fixed_polygons(p._pixels(flat).reshape(-1, 4, 2)[front], p.canvas.shape)))
    for k, colour in enumerate(colours):
        if not in_front[k]:
            p.polygon(quads[k], tuple(float(c) for c in colour))
        elif fixed[k] is not None:
            cv2.fillPoly(p.canvas, [fixed[k]], tuple(float(c) for c in colour), cv2.LINE_AA, SHIFT)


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
        p.shade(albedo, -across if gauge_side else across, here),
        p.shade(albedo, -along, here),
        p.shade(albedo * 1.2, up, here, 0.15),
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
    px = p._pixels(flat).reshape(len(zs), 3, 4, 2)[keep]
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
    pixels = p._pixels(flat).reshape(rings.shape[0], rings.shape[1], 2)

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
    colours = shade_many(p, np.asarray(albedo), np.asarray(normals), points, np.asarray(gloss))
    for k, i in enumerate(segments):
        fill([i, i + 1], colours[k])
    for k in range(3):
        fill([len(profile) + k], colours[len(segments) + k])


def draw_platform(p: Painter, x: float, ground_y: float) -> None:
    """A platform wall beside the track on the field side, with its lighter coping and edge line."""
    face = np.array([-1.0, 0.0, 0.0])
    z0, z1 = -1500.0, 9000.0
    wall = np.array([[x, ground_y - 50, z0], [x, 640.0, z0], [x, 640.0, z1], [x, ground_y - 50, z1]])
    p.polygon(wall, p.shade(np.array([0.55, 0.53, 0.5]), face, wall[0] + np.array([0, 0, 1500.0])))
    coping = np.array([[x - 60, 640.0, z0], [x - 60, 760.0, z0], [x - 60, 760.0, z1], [x - 60, 640.0, z1]])
    p.polygon(coping, p.shade(np.array([0.75, 0.74, 0.7]), face, coping[0] + np.array([0, 0, 1500.0])))
    line = np.array([[x - 61, 700.0, z0], [x - 61, 740.0, z0], [x - 61, 740.0, z1], [x - 61, 700.0, z1]])
    p.polygon(line, p.shade(np.array([0.85, 0.75, 0.15]), face, line[0] + np.array([0, 0, 1500.0])))


def _grid(window: Window) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """Full-frame pixel coordinates of a coarse grid over the window, and its shape.

    The grid is the full frame's own (sample k at k·step + (step − 1)/2), so a window's smooth
    fields are the full frame's, wherever the window lies.
    """
    x, y, w, h = window
    kx, ky = x // FIELD_STEP - 1, y // FIELD_STEP - 1
    gw, gh = (x + w) // FIELD_STEP - kx + 2, (y + h) // FIELD_STEP - ky + 2
    xs = (kx + np.arange(gw)) * FIELD_STEP + (FIELD_STEP - 1) / 2
    ys = (ky + np.arange(gh)) * FIELD_STEP + (FIELD_STEP - 1) / 2
    gx, gy = np.meshgrid(xs, ys)
    return gx, gy, (gw, gh)


def _upsample(field: np.ndarray, window: Window) -> np.ndarray:
    """A coarse field from _grid at the window's full resolution (same dtype and channels)."""
    # window pixel u is full-frame x + u, which is grid sample (x + u − (step − 1)/2)/step − kx
    x, y = window[0], window[1]
    ox = (x - (FIELD_STEP - 1) / 2) / FIELD_STEP - (x // FIELD_STEP - 1)
    oy = (y - (FIELD_STEP - 1) / 2) / FIELD_STEP - (y // FIELD_STEP - 1)
    m = np.array([[1.0 / FIELD_STEP, 0, ox], [0, 1.0 / FIELD_STEP, oy]], dtype=np.float64)
    if field.dtype == np.float64:
        field = field.astype(np.float32)
    return cv2.warpAffine(field, m, (window[2], window[3]), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_REPLICATE)


def _blend_band(canvas: np.ndarray, weight: np.ndarray, colour: tuple[int, int, int], window: Window) -> None:
    """Blend the canvas towards a colour by a coarse weight field (0..1), only where it is not 0."""
    rows = np.flatnonzero(weight.max(axis=1) > 0.0)
    if len(rows) == 0:
        return
    # below grid row rows[-1] + 1 the interpolated weight is 0: stop at that row's pixel
    first_zero = (window[1] // FIELD_STEP - 1 + int(rows[-1]) + 1) * FIELD_STEP + FIELD_STEP - window[1]
    last = int(np.clip(first_zero, 1, window[3]))
    band = _upsample(weight, (window[0], window[1], window[2], last))
    w64 = np.round(band * 64.0).astype(np.uint8)
    w64 = cv2.merge([w64, w64, w64])
    kept = cv2.multiply(canvas[:last], cv2.subtract((64.0, 64.0, 64.0, 0.0), w64), scale=1 / 64.0)
    far = cv2.multiply(w64, (float(colour[0]), float(colour[1]), float(colour[2]), 0.0), scale=1 / 64.0)
    canvas[:last] = cv2.add(kept, far)


def draw_ground(p: Painter, pose: Pose, window: Window) -> None:
    """The track bed: its texture warped onto the ground plane, fogged far away, sky above the horizon."""
    scene, camera = p.scene, p.camera
    tex = scene.texture
    image = scene.ground_image(pose.blur_mm)
    z0 = -1000.0 - (pose.track_mm % tex.period_mm)
    s = tex.texel_mm
    H = camera.plane_homography(np.array([tex.x0, scene.ground_y, z0]), np.array([s, 0, 0.0]), np.array([0, 0, s]))
    # texel (c, r) has its centre at c, r: the homography maps those centres to pixel centres
    T = np.array([[1.0, 0, -window[0]], [0, 1.0, -window[1]], [0, 0, 1.0]]) @ H
    cv2.warpPerspective(image, T, (window[2], window[3]), dst=p.canvas, flags=cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=scene.far_colour)
    gx, gy, _ = _grid(window)
    rays = np.stack([gx, gy, np.ones_like(gx)], -1) @ np.linalg.inv(camera.K).T @ camera.R
    below = rays[..., 1] < -1e-6
    t = np.where(below, (scene.ground_y - camera.C[1]) / np.where(below, rays[..., 1], -1.0), np.inf)
    dist = np.where(below, t * np.hypot(rays[..., 0], rays[..., 2]), np.inf)
    _blend_band(p.canvas, np.clip((dist - 3500.0) / 3500.0, 0.0, 1.0), scene.far_colour, window)


def add_noise(image: np.ndarray, scene: Scene, window: Window, gain: float) -> None:
    """Add the scene's sensor-noise tile × gain to a window image in place, tile by tile (saturating)."""
    x0, y0, w, h = window
    tile = scene.noise
    size = tile.shape[0]
    y = 0
    while y < h:
        ty = (y0 + y) % size
        rows = min(h - y, size - ty)
        x = 0
        while x < w:
            tx = (x0 + x) % size
            cols = min(w - x, size - tx)
            block = image[y:y + rows, x:x + cols]
            block[:] = cv2.addWeighted(block, 1.0, tile[ty:ty + rows, tx:tx + cols], gain, 0.0, dtype=cv2.CV_8U)
            x += cols
        y += rows


def apply_light(scene: Scene, pose: Pose, window: Window, canvas: np.ndarray) -> np.ndarray:
    """Exposure, LED fall-off, shadow edge, grime and colour cast; then sensor noise and blur; uint8 RGB."""
    light = scene.params.light
    cam = scene.params.camera
    gx, gy, _ = _grid(window)
    r2 = (gx - cam.width / 2) ** 2 + (gy - cam.height / 2) ** 2
    illum = light.exposure * pose.light * (1.0 + light.led * np.exp(-r2 / (2 * light.led_sigma**2)))
    a, b, c = light.shadow_line
    if a or b:
        illum *= 1.0 - light.shadow_depth / (1.0 + np.exp(-(a * gx + b * gy + c) / 25.0))
    step = cam.width / scene.grime.shape[1]
    gi = np.clip((gy / step).astype(int), 0, scene.grime.shape[0] - 1)
    gj = np.clip((gx / step).astype(int), 0, scene.grime.shape[1] - 1)
    illum *= 1.0 + 0.12 * scene.grime[gi, gj]
    # light in fixed point: 64 is a gain of 1 (gains up to 4)
    gains = np.clip(illum[..., None] * np.asarray(light.tint) * 64.0, 0, 255).astype(np.uint8)
    field = _upsample(gains, window)
    out = cv2.multiply(canvas, field, scale=1 / 64.0)
    sigma = light.noise * (0.7 + 0.35 / max(light.exposure * pose.light, 0.05))
    add_noise(out, scene, window, sigma / NOISE_SCALE)
    if light.blur > 0.3:
        out = cv2.GaussianBlur(out, (0, 0), light.blur)
    return out


def render(scene: Scene, pose: Pose | None = None, window: Window | None = None) -> np.ndarray:
    """One window (default: the full frame) of the scene in a pose, H×W×3 uint8 RGB."""
    pose = pose or Pose()
    cam = scene.params.camera
    window = window or (0, 0, cam.width, cam.height)
    camera = pose_camera(scene, pose)
    ground = np.empty((window[3], window[2], 3), dtype=np.uint8)
    draw_ground(Painter(scene, camera, window, ground), pose, window)
    # shapes go onto a supersampled copy of the ground; averaging it down gives their edges
    # exact coverage, and leaves the ground itself unchanged
    p = Painter(scene, camera, window, supersampled(ground))
    if scene.platform_x is not None:
        draw_platform(p, scene.platform_x, scene.ground_y)
    rail_w = scene.params.rail.head_width
    span = (-300.0, 3000.0)
    p.blades([t for t in scene.tufts if t.blades[0, 0, 0] > rail_w / 2], pose.track_mm, span)
    for rail in sorted(scene.rails, key=lambda r: -abs(r.x + rail_w / 2 - camera.C[0])):
        draw_fastenings(p, rail, pose, gauge_side=False)
        draw_rail(p, rail, scene.ground_y)
        draw_fastenings(p, rail, pose, gauge_side=True)
    gauge_tufts = [t for t in scene.tufts if t.blades[0, 0, 0] <= rail_w / 2]
    p.blades([t for t in gauge_tufts if t.blades[0, 0, 2] > 0], pose.track_mm, span)
    draw_wheel(p, pose)
    p.blades([t for t in gauge_tufts if t.blades[0, 0, 2] <= 0], pose.track_mm, span)
    p.blades(pose.occluders, 0.0, (-1e9, 1e9))
    return apply_light(scene, pose, window, downsampled(p.canvas))
