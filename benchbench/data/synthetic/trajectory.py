"""Per-frame motion of a sequence: speed, lateral displacement D(t), bounce, vibration, light, blur."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

EXPOSURE_S = 1.0 / 250.0
"""Shutter time: the track bed smears by speed × this during one exposure."""
HUNTING_WAVELENGTH_M = (14.0, 24.0)
"""Kinematic wavelength of hunting; its frequency is speed / wavelength, kept within 0.5–3 Hz."""


@dataclass
class Interval:
    """A marked corner case: its label and its frames [start, end)."""

    label: str
    start: int
    end: int


@dataclass
class Motion:
    """Per-frame arrays (length = frames) of everything that moves."""

    time_s: np.ndarray
    speed_kmh: np.ndarray
    track_mm: np.ndarray
    wheel_dx: np.ndarray
    wheel_dy: np.ndarray
    camera_shift: np.ndarray
    camera_tilt: np.ndarray
    light: np.ndarray
    blur_mm: np.ndarray


def smooth_noise(rng: np.random.Generator, frames: int, fps: float, corner_hz: float, scale: float) -> np.ndarray:
    """Band-limited noise (frames,) with standard deviation `scale` and content below corner_hz."""
    white = rng.standard_normal(frames + 64)
    width = max(1, int(fps / max(corner_hz, 1e-3)))
    kernel = np.hanning(2 * width + 1)
    smooth = np.convolve(white, kernel / kernel.sum(), mode="same")[32:32 + frames]
    return smooth / (smooth.std() + 1e-12) * scale


def speed_profile(rng: np.random.Generator, frames: int, fps: float, speed_range: tuple[float, float]) -> np.ndarray:
    """Speed in km/h per frame: a slow wander (accelerating, braking) inside the range."""
    lo, hi = speed_range
    wander = smooth_noise(rng, frames, fps, 0.05, 1.0)
    return lo + (hi - lo) * (0.5 + 0.5 * np.tanh(wander + rng.uniform(-0.5, 0.5)))


def lateral_displacement(rng: np.random.Generator, time_s: np.ndarray, speed_kmh: np.ndarray, fps: float,
                         amplitude_mm: float, drift_mm: float, limits: tuple[float, float]) -> np.ndarray:
    """Lateral wheel shift (mm) per frame: hunting-like oscillation plus drift, inside the flange clearance.

    The oscillation's frequency follows the speed (0.5–3 Hz); the shift is squashed softly into
    `limits`, as the flanges stop the wheelset at the clearance.
    """
    wavelength = rng.uniform(*HUNTING_WAVELENGTH_M)
    freq = np.clip(speed_kmh / 3.6 / wavelength, 0.5, 3.0)
    phase = 2 * np.pi * np.cumsum(freq) / fps + rng.uniform(0, 2 * np.pi)
    envelope = amplitude_mm * (0.6 + 0.4 * np.abs(smooth_noise(rng, len(time_s), fps, 0.1, 1.0)))
    drift = drift_mm * np.tanh(smooth_noise(rng, len(time_s), fps, 0.05, 1.0))
    raw = envelope * np.sin(phase) + drift + smooth_noise(rng, len(time_s), fps, 4.0, 0.15)
    lo, hi = limits
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    return centre + half * np.tanh((raw - centre) / half)


def bounce(frames: int, fps: float, at: int, height_mm: float) -> np.ndarray:
    """A damped vertical oscillation starting at frame `at` (a wheel bounce)."""
    t = (np.arange(frames) - at) / fps
    pulse = height_mm * np.exp(-np.clip(t, 0, None) * 6.0) * np.sin(2 * np.pi * 7.0 * np.clip(t, 0, None))
    return np.where(t >= 0, pulse, 0.0)


def light_dip(frames: int, fps: float, start: int, end: int, level: float) -> np.ndarray:
    """Light multiplier going to `level` between two frames, with 0.3 s ramps (shadow, tunnel, sun)."""
    t = np.arange(frames)
    ramp = max(1.0, 0.3 * fps)
    inside = np.clip(np.minimum(t - start, end - t) / ramp, 0.0, 1.0)
    return 1.0 + (level - 1.0) * inside
