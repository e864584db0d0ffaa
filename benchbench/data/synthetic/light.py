"""What the camera makes of a drawn window: exposure, LED fall-off, shadow, grime, tint, sensor noise and blur."""

from __future__ import annotations

import cv2
import numpy as np

from benchbench.data.synthetic.fields import grid, upsample
from benchbench.data.synthetic.raster import Window
from benchbench.data.synthetic.scene import NOISE_SCALE, Pose, Scene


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
    gx, gy = grid(window)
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
    field = upsample(gains, window)
    out = cv2.multiply(canvas, field, scale=1 / 64.0)
    sigma = light.noise * (0.7 + 0.35 / max(light.exposure * pose.light, 0.05))
    add_noise(out, scene, window, sigma / NOISE_SCALE)
    if light.blur > 0.3:
        out = cv2.GaussianBlur(out, (0, 0), light.blur)
    return out
