"""The track bed of a window: its texture warped onto the ground plane, fogged far away, sky above the horizon."""

from __future__ import annotations

import cv2
import numpy as np

from benchbench.data.synthetic.fields import blend_band, grid
from benchbench.data.synthetic.painter import Painter
from benchbench.data.synthetic.raster import Window
from benchbench.data.synthetic.scene import Pose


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
    gx, gy = grid(window)
    rays = np.stack([gx, gy, np.ones_like(gx)], -1) @ np.linalg.inv(camera.K).T @ camera.R
    below = rays[..., 1] < -1e-6
    t = np.where(below, (scene.ground_y - camera.C[1]) / np.where(below, rays[..., 1], -1.0), np.inf)
    dist = np.where(below, t * np.hypot(rays[..., 0], rays[..., 2]), np.inf)
    blend_band(p.canvas, np.clip((dist - 3500.0) / 3500.0, 0.0, 1.0), scene.far_colour, window)
