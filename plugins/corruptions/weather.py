"""Weather on the lens: snow (streaked flakes, whitened scene), frost (ice texture overlay), fog (plasma)."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from benchbench.core.contracts import CorruptionConfig
from benchbench_plugins.corruptions.base import PhotometricCorruption, level
from benchbench_plugins.corruptions.fractal import plasma_fractal
from benchbench_plugins.corruptions.frost_texture import FrostRecipe, frost_texture
from benchbench_plugins.corruptions.blend import blend_towards
from benchbench_plugins.corruptions.kernels import convolve, line_kernel
from benchbench_plugins.corruptions.sampling import standard_normal


class Snow(PhotometricCorruption):
    """Falling snow after ImageNet-C: thresholded zoomed noise streaked by motion blur, on a
    whitened scene. Per-severity tables: flake layer mean/std, zoom (flake size), threshold
    (fewer flakes higher), streak length/σ in pixels, and how much of the scene is kept unwhitened."""

    @dataclass
    class Config(CorruptionConfig):
        mean: list[float] = field(default_factory=lambda: [0.1, 0.1, 0.15, 0.25, 0.3])
        std: list[float] = field(default_factory=lambda: [0.2, 0.2, 0.3, 0.3, 0.3])
        zoom: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.75, 2.25, 1.25])
        threshold: list[float] = field(default_factory=lambda: [0.6, 0.5, 0.55, 0.6, 0.65])
        streak_length: list[float] = field(default_factory=lambda: [16.0, 20.0, 20.0, 24.0, 28.0])
        streak_sigma: list[float] = field(default_factory=lambda: [3.0, 4.0, 4.0, 6.0, 12.0])
        keep: list[float] = field(default_factory=lambda: [0.95, 0.9, 0.9, 0.85, 0.8])
        angle_deg: list[float] = field(default_factory=lambda: [-135.0, -45.0])
        """Range the fall direction is drawn from (degrees, counter-clockwise from +x: -90 is down)."""

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Snowy image."""
        cfg = self.config
        height, width = image.shape[:2]
        zoom = float(level(cfg.zoom, severity))
        small = (max(1, int(np.ceil(height / zoom))), max(1, int(np.ceil(width / zoom))))
        flakes = standard_normal(rng, small)
        flakes *= np.float32(level(cfg.std, severity))
        flakes += np.float32(level(cfg.mean, severity))
        if small != (height, width):
            flakes = cv2.resize(flakes, (width, height), interpolation=cv2.INTER_LINEAR)
        cv2.threshold(flakes, float(level(cfg.threshold, severity)), 0.0, cv2.THRESH_TOZERO, dst=flakes)
        cv2.threshold(flakes, 1.0, 1.0, cv2.THRESH_TRUNC, dst=flakes)
        angle = float(rng.uniform(*cfg.angle_deg))
        kernel = line_kernel(float(level(cfg.streak_length, severity)), angle, sigma=float(level(cfg.streak_sigma, severity)))
        streaks = convolve(flakes, kernel, reuse=False)
        streaks += streaks[::-1, ::-1]
        streaks *= np.float32(255)
        # keep·x + (1 − keep)·max(x, 1.5·grey + ½) = x + (1 − keep)·max(0, 1.5·grey + ½ − x), in 0..255
        scene = image.astype(np.float32)
        white = cv2.cvtColor(scene, cv2.COLOR_RGB2GRAY)
        white *= np.float32(1.5)
        white += np.float32(127.5)
        lift = np.subtract(white[..., None], scene)
        np.maximum(lift, 0, out=lift)
        lift *= np.float32(1 - float(level(cfg.keep, severity)))
        lift += scene
        lift += streaks[..., None]
        return cv2.convertScaleAbs(lift)


class Frost(PhotometricCorruption):
    """Frost on the lens: ice of colour `colour` composited over the scene with opacity
    `opacity[s]` × the ice texture's intensity, the texture a random crop (and flip) of one of
    `textures` procedural ice textures grown from `texture_seed`.

    ImageNet-C adds a frost photograph to the dimmed image; a translucent layer is what ice on
    glass is, and compositing makes each severity strictly further from the clean image.
    """

    @dataclass
    class Config(CorruptionConfig):
        opacity: list[float] = field(default_factory=lambda: [0.45, 0.6, 0.72, 0.84, 0.95])
        colour: list[int] = field(default_factory=lambda: [225, 238, 255])
        textures: int = 3
        texture_size: int = 512
        texture_seed: int = 0

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Frosted image."""
        cfg = self.config
        height, width = image.shape[:2]
        index, flip_x, flip_y = (int(v) for v in rng.integers(0, (cfg.textures, 2, 2)))
        texture = frost_texture(FrostRecipe(size=cfg.texture_size), cfg.texture_seed * 1009 + index)
        if texture.shape[0] < height or texture.shape[1] < width:
            side = int(np.ceil(texture.shape[0] * max(height / texture.shape[0], width / texture.shape[1])))
            texture = cv2.resize(texture, (side, side), interpolation=cv2.INTER_LINEAR)
        top = int(rng.integers(0, texture.shape[0] - height + 1))
        left = int(rng.integers(0, texture.shape[1] - width + 1))
        patch = texture[top : top + height, left : left + width]
        patch = patch[:, ::-1] if flip_x else patch
        patch = patch[::-1] if flip_y else patch
        alpha = patch.astype(np.float32) * np.float32(float(level(cfg.opacity, severity)) / 255)
        return blend_towards(image, alpha, cfg.colour)


class Fog(PhotometricCorruption):
    """Fog by the atmospheric scattering model: scene·t + airlight·(1 − t) with transmission
    t = exp(−density[s]·(floor + plasma)), the plasma fractal (diamond-square) of roughness
    `decay[s]` giving the uneven thickness of the fog bank."""

    @dataclass
    class Config(CorruptionConfig):
        density: list[float] = field(default_factory=lambda: [0.4, 0.65, 0.9, 1.2, 1.6])
        decay: list[float] = field(default_factory=lambda: [2.0, 2.0, 1.7, 1.5, 1.4])
        floor: float = 0.3
        airlight: float = 0.82
        """Brightness of the fog (share of full scale)."""

    def apply(self, image: np.ndarray, severity: int, rng: np.random.Generator) -> np.ndarray:
        """Foggy image."""
        cfg = self.config
        height, width = image.shape[:2]
        size = 1 << int(np.ceil(np.log2(max(height, width, 2))))
        plasma = plasma_fractal(size, float(level(cfg.decay, severity)), rng)[:height, :width]
        thickness = (plasma + np.float32(cfg.floor)) * np.float32(-float(level(cfg.density, severity)))
        haze = 1 - cv2.exp(thickness)
        return blend_towards(image, haze, 255.0 * cfg.airlight)
