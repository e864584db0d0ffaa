"""Dirt and dust on the lens: out-of-focus opaque blobs of irregular shape."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from benchbench.core.contracts import CorruptionConfig
from benchbench_plugins.corruptions.base import PhotometricCorruption, level
from benchbench_plugins.corruptions.blend import blend_towards


class Occlusion(PhotometricCorruption):
    """`count[s]` dirt blobs of radius `radius[s]` (share of the shorter image side), each a
    cluster of `lobes` ellipses, blurred because the lens is far out of the focal plane, blended
    over the scene in one dirt colour at an opacity drawn from `opacity`."""

    @dataclass
    class Config(CorruptionConfig):
        count: list[int] = field(default_factory=lambda: [1, 2, 3, 4, 5])
        radius: list[float] = field(default_factory=lambda: [0.08, 0.1, 0.12, 0.14, 0.16])
        lobes: int = 4
        opacity: list[float] = field(default_factory=lambda: [0.75, 0.97])
        softness: float = 0.25
        """Edge blur σ as a share of the blob radius."""
        colour: list[int] = field(default_factory=lambda: [95, 85, 70])
        colour_jitter: int = 45
        mask_scale: int = 4
        """The mask is drawn at 1/mask_scale resolution (it is blurred anyway)."""

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Image with dirt on the lens."""
        cfg = self.config
        height, width = image.shape[:2]
        most = max(int(c) for c in cfg.count)
        # Every severity draws the same numbers, so a seed gives the same blobs, more and larger.
        centres = rng.random((most, 2))
        lobes = rng.random((most, cfg.lobes, 5))
        opacities = rng.uniform(*cfg.opacity, most)
        tint = rng.uniform(-1.0, 1.0)
        count = int(level(cfg.count, severity))
        scale = max(1, int(cfg.mask_scale))
        small_h, small_w = max(1, height // scale), max(1, width // scale)
        radius = float(level(cfg.radius, severity)) * min(small_h, small_w)
        mask = np.zeros((small_h, small_w), dtype=np.float32)
        for centre, blob, opacity in zip(centres[:count], lobes[:count], opacities[:count]):
            cx, cy = centre[0] * small_w, centre[1] * small_h
            for dx, dy, axis_a, axis_b, angle in blob:
                x = cx + (dx - 0.5) * radius
                y = cy + (dy - 0.5) * radius
                axes = (int(16 * radius * (0.4 + 0.6 * axis_a)), int(16 * radius * (0.4 + 0.6 * axis_b)))
                cv2.ellipse(mask, (int(16 * x), int(16 * y)), axes, 360.0 * angle, 0, 360, float(opacity), -1, cv2.LINE_AA, 4)
        mask = cv2.GaussianBlur(mask, (0, 0), max(0.5, cfg.softness * radius))
        mask = cv2.resize(mask, (width, height), interpolation=cv2.INTER_LINEAR)
        colour = np.clip(np.asarray(cfg.colour, dtype=np.float32) + tint * cfg.colour_jitter, 0, 255)
        return blend_towards(image, mask, colour)
