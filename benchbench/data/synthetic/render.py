"""Rendering a window of a scene's full frame: track bed, rails, wheel, vegetation, then light.

Any window (x, y, w, h) of the 1920×1080 frame can be rendered on its own and gives the same
picture as that part of the full frame (up to sensor noise at its edges), so RoI crops cost a
crop's pixels, not a full frame's.
"""

from __future__ import annotations

import numpy as np

from benchbench.data.synthetic.ground import draw_ground
from benchbench.data.synthetic.light import apply_light
from benchbench.data.synthetic.objects import draw_fastenings, draw_platform, draw_rail, draw_wheel
from benchbench.data.synthetic.painter import Painter
from benchbench.data.synthetic.projection import pose_camera
from benchbench.data.synthetic.raster import Window, downsampled, supersampled
from benchbench.data.synthetic.scene import Pose, Scene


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
