"""Pinhole camera of the scene: pose from the sampled parameters, projection, ground homography."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from benchbench.data.synthetic.params import CameraParams


@dataclass
class Camera:
    """Intrinsics K and world-to-camera rotation R (rows: image right, image down, forward) and centre C."""

    K: np.ndarray
    R: np.ndarray
    C: np.ndarray
    width: int
    height: int

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3) in camera coordinates (N, 3); z is the depth along the optical axis."""
        return (np.asarray(points, dtype=np.float64) - self.C) @ self.R.T

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3) to pixel coordinates (N, 2), pixel-centre convention."""
        cam = self.to_camera(points)
        uvw = cam @ self.K.T
        return uvw[:, :2] / uvw[:, 2:3]

    def depth(self, points: np.ndarray) -> np.ndarray:
        """Depth along the optical axis of world points (N,), in mm."""
        return self.to_camera(points)[:, 2]

    def plane_homography(self, origin: np.ndarray, axis_u: np.ndarray, axis_v: np.ndarray) -> np.ndarray:
        """3×3 map from plane coordinates (u, v, 1) — point = origin + u·axis_u + v·axis_v — to pixels."""
        columns = np.stack([axis_u, axis_v, np.asarray(origin, dtype=np.float64) - self.C], axis=1)
        return self.K @ self.R @ columns

    @property
    def focal(self) -> float:
        """Focal length in pixels."""
        return float(self.K[0, 0])


def _look_rotation(forward: np.ndarray, roll_deg: float) -> np.ndarray:
    """Rotation whose rows are image right (world +X side), image down and `forward`."""
    z = forward / np.linalg.norm(forward)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x /= np.linalg.norm(x)
    down = np.array([0.0, -1.0, 0.0])
    y = down - (down @ z) * z
    y -= (y @ x) * x
    y /= np.linalg.norm(y)
    roll = np.deg2rad(roll_deg)
    c, s = np.cos(roll), np.sin(roll)
    return np.stack([c * x + s * y, -s * x + c * y, z])


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation turning unit vector a into unit vector b."""
    axis = np.cross(a, b)
    sin = np.linalg.norm(axis)
    if sin < 1e-12:
        return np.eye(3)
    angle = np.arctan2(sin, float(a @ b))
    return cv2.Rodrigues(axis / sin * angle)[0]


def build_camera(params: CameraParams, scale_point: np.ndarray) -> Camera:
    """The camera of `params`: it sees the target at params.target_px with mm_per_px at `scale_point`."""
    position = np.asarray(params.position, dtype=np.float64)
    target = np.asarray(params.target, dtype=np.float64)
    look = _look_rotation(target - position, params.roll_deg)
    centre = np.array([(params.width - 1) / 2.0, (params.height - 1) / 2.0])
    focal = float(np.linalg.norm(target - position)) / params.mm_per_px
    # the focal length depends on the depth of the scale point, which depends on the final
    # orientation: a few fixed-point steps converge to well below a micro-pixel
    for _ in range(6):
        ray = np.array([(params.target_px[0] - centre[0]) / focal, (params.target_px[1] - centre[1]) / focal, 1.0])
        R = _rotation_between(np.array([0.0, 0.0, 1.0]), ray / np.linalg.norm(ray)) @ look
        depth = float((R @ (np.asarray(scale_point) - position))[2])
        focal = depth / params.mm_per_px
    K = np.array([[focal, 0.0, centre[0]], [0.0, focal, centre[1]], [0.0, 0.0, 1.0]])
    return Camera(K=K, R=R, C=position, width=params.width, height=params.height)


def clip_near(points: np.ndarray, camera: Camera, near: float = 30.0) -> np.ndarray:
    """A planar polygon (N, 3) clipped to the part at depth ≥ near (Sutherland–Hodgman, one plane)."""
    depth = camera.depth(points)
    out: list[np.ndarray] = []
    count = len(points)
    for i in range(count):
        j = (i + 1) % count
        a, b, da, db = points[i], points[j], depth[i], depth[j]
        if da >= near:
            out.append(a)
        if (da >= near) != (db >= near):
            t = (near - da) / (db - da)
            out.append(a + t * (b - a))
    return np.asarray(out, dtype=np.float64).reshape(-1, 3)
