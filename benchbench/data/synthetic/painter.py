"""Drawing shaded world shapes into one window of the frame, on a supersampled canvas."""

from __future__ import annotations

import cv2
import numpy as np

from benchbench.data.synthetic.camera import Camera, clip_near
from benchbench.data.synthetic.raster import SCALE, SHIFT, SUPERSAMPLE, Window, fill_exact, to_subpixels
from benchbench.data.synthetic.scene import Scene, Tuft
from benchbench.data.synthetic.shading import shade


class Painter:
    """Draws shaded world polygons into one window of the frame, on a supersampled canvas."""

    def __init__(self, scene: Scene, camera: Camera, window: Window, canvas: np.ndarray) -> None:
        self.scene, self.camera, self.canvas = scene, camera, canvas
        self.offset = np.array(window[:2], dtype=np.float64)
        self.sun = np.asarray(scene.params.light.sun)

    def colours(self, albedo: np.ndarray, normals: np.ndarray, points: np.ndarray, gloss: np.ndarray) -> np.ndarray:
        """Colours (N, 3) in 0..255 of N surfaces of the scene, as this camera sees them."""
        return shade(albedo, normals, points, gloss, self.sun, self.camera.C)

    def colour(self, albedo: np.ndarray | tuple, normal: np.ndarray, point: np.ndarray, gloss: float = 0.0) -> tuple:
        """The colour (0..255) of one surface, as cv2 takes it."""
        rgb = self.colours(np.asarray(albedo, dtype=np.float64)[None], np.asarray(normal, dtype=np.float64)[None],
                           np.asarray(point, dtype=np.float64)[None], np.array([gloss]))[0]
        return tuple(float(c) for c in rgb)

    def pixels(self, points: np.ndarray) -> np.ndarray:
        """Canvas sub-pixel coordinates (float) of world points; pixel centres stay at integers."""
        return to_subpixels(self.camera.project(points) - self.offset)

    def fill(self, polygons: np.ndarray | list[np.ndarray], colour: tuple) -> None:
        """Fill polygons ((M, N, 2), or a list of (N, 2)) in canvas sub-pixels with one colour."""
        fill_exact(self.canvas, polygons, colour)

    def polygon(self, points: np.ndarray, colour: tuple) -> None:
        """Fill a planar world polygon, clipped to the part in front of the camera."""
        clipped = clip_near(points, self.camera)
        if len(clipped) >= 3:
            self.fill([self.pixels(clipped)], colour)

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
            px = np.round(self.pixels(flat) * SCALE).astype(np.int32).reshape(pts.shape[0], pts.shape[1], 2)
            width_px = self.camera.focal * tuft.width_mm / float(depth[:, 0].mean())
            thickness = max(1, int(round(width_px * SUPERSAMPLE)))
            colour = self.colour(np.asarray(tuft.colour) / 255.0, np.array([0.0, 1.0, -0.3]), flat[0])
            cv2.polylines(self.canvas, list(px), False, colour, thickness, cv2.LINE_AA, SHIFT)
