"""Geometric augmentations that move the keypoints with the pixels: hflip, rotation, perspective,
random_crop.

All use the pixel-centre convention of benchbench.core.keypoints (pixel (i, j) centred at x=j, y=i),
which is also OpenCV's for warps, so a point and the pixel under it move together exactly.
Magnitudes come from per-severity tables as bands: severity s draws from (table[s-2], table[s]],
so severities 1..5 together cover 0..table[-1] and each one lies further from the clean image.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass, field
from typing import Callable

import cv2
import numpy as np

from benchbench.core.contracts import Corruption, CorruptionConfig
from benchbench.core.keypoints import CROP_SIZE, as_keypoints, crop_offset
from benchbench_plugins.corruptions.base import band, check_image


MatrixFamily = Callable[[float], np.ndarray]
"""The 3×3 matrices of one random draw as a function of a shrink factor in [0, 1] (0: identity)."""


class GeometricCorruption(Corruption):
    """A corruption that moves pixels, and the keypoints with them."""

    geometric = True

    def __call__(
        self,
        image: np.ndarray,
        severity: int,
        rng: np.random.Generator,
        keypoints: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The transformed image and keypoints (None stays None, NaN rows stay NaN)."""
        points = None if keypoints is None else as_keypoints(keypoints)
        return self.transform(check_image(image), int(severity), rng, points)

    @abstractmethod
    def transform(
        self, image: np.ndarray, severity: int, rng: np.random.Generator, keypoints: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The transformed image and keypoints."""


class HorizontalFlip(GeometricCorruption):
    """Mirror left–right: x -> W − 1 − x; the severity has no effect.

    The keypoint rows keep their names: P_r1 stays the gauge-side rail edge. Gauge side is not a
    fixed image side but the side where the wheel flange runs, and the flange is mirrored with
    everything else, so the edge next to it in the mirrored image is the mirrored gauge-side edge.
    (Unlike left/right body joints in human pose, nothing here is named by chirality, so no rows
    are swapped.) A mirrored crop looks like the wheel on the other rail; its displacement
    D = (x_w − x_r1)·mm_per_px changes sign, which is why flips belong to training, not to
    sequences whose displacement is measured.
    """

    @dataclass
    class Config(CorruptionConfig):
        severity: int = 1

    def transform(
        self, image: np.ndarray, severity: int, rng: np.random.Generator, keypoints: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Mirrored image and keypoints."""
        if keypoints is not None:
            keypoints = keypoints.copy()
            keypoints[:, 0] = image.shape[1] - 1 - keypoints[:, 0]
        return cv2.flip(image, 1), keypoints


@dataclass
class WarpConfig(CorruptionConfig):
    """What the warps share: how they fill uncovered pixels and keep keypoints in view."""

    fill: int = 0
    """Value of pixels the warp uncovers (black: no fake edges, unlike reflected borders)."""
    keep_inside: bool = True
    """Where a keypoint would leave the image (closer than `margin` to its edge), halve the
    transformation's magnitude until all stay inside (identity after four tries)."""
    margin: float = 4.0


class Warp(GeometricCorruption):
    """A projective warp of the whole image by a randomly drawn matrix."""

    Config = WarpConfig

    @abstractmethod
    def matrix(self, shape: tuple[int, int], severity: int, rng: np.random.Generator) -> MatrixFamily:
        """The matrices of this random draw."""

    def transform(
        self, image: np.ndarray, severity: int, rng: np.random.Generator, keypoints: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The warped image and keypoints."""
        height, width = image.shape[:2]
        family = self.matrix((height, width), severity, rng)
        factors = (1.0, 0.5, 0.25, 0.125, 0.0) if self.config.keep_inside and keypoints is not None else (1.0,)
        for factor in factors:
            matrix = family(factor)
            moved = None if keypoints is None else project(matrix, keypoints)
            if moved is None or inside(moved, (height, width), self.config.margin):
                break
        fill = (self.config.fill,) * 3
        if np.allclose(matrix[2], (0.0, 0.0, 1.0)):
            warped = cv2.warpAffine(image, matrix[:2], (width, height), flags=cv2.INTER_LINEAR, borderValue=fill)
        else:
            warped = cv2.warpPerspective(image, matrix, (width, height), flags=cv2.INTER_LINEAR, borderValue=fill)
        return warped, moved


def project(matrix: np.ndarray, keypoints: np.ndarray) -> np.ndarray:
    """Keypoints mapped through a 3×3 projective matrix (NaN rows stay NaN)."""
    homogeneous = np.concatenate([keypoints.astype(np.float64), np.ones((len(keypoints), 1))], axis=1) @ matrix.T
    return (homogeneous[:, :2] / homogeneous[:, 2:]).astype(np.float32)


def inside(keypoints: np.ndarray, shape: tuple[int, int], margin: float) -> bool:
    """Whether every known keypoint lies at least `margin` inside an image of this shape."""
    known = keypoints[np.isfinite(keypoints).all(axis=1)]
    height, width = shape
    return bool(
        np.all((known[:, 0] >= margin) & (known[:, 0] <= width - 1 - margin)
               & (known[:, 1] >= margin) & (known[:, 1] <= height - 1 - margin))
    )


class Rotation(Warp):
    """Rotation about the image centre by ±`max_deg` band of the severity (camera roll)."""

    @dataclass
    class Config(WarpConfig):
        max_deg: list[float] = field(default_factory=lambda: [2.0, 4.0, 6.0, 8.0, 10.0])

    def matrix(self, shape: tuple[int, int], severity: int, rng: np.random.Generator) -> MatrixFamily:
        """Rotation matrices about the centre, angle scaled by the factor."""
        u, flip = rng.random(2)
        angle = band(self.config.max_deg, severity, u) * (1.0 if flip < 0.5 else -1.0)
        centre = ((shape[1] - 1) / 2.0, (shape[0] - 1) / 2.0)

        def family(factor: float) -> np.ndarray:
            return np.vstack([cv2.getRotationMatrix2D(centre, angle * factor, 1.0), (0.0, 0.0, 1.0)])

        return family


class Perspective(Warp):
    """Each image corner moved in a random direction by the `shift` band of the severity (share
    of the image size): the view from a slightly different camera orientation."""

    @dataclass
    class Config(WarpConfig):
        shift: list[float] = field(default_factory=lambda: [0.02, 0.04, 0.06, 0.08, 0.1])

    def matrix(self, shape: tuple[int, int], severity: int, rng: np.random.Generator) -> MatrixFamily:
        """Homographies taking the corners to their moved places, moves scaled by the factor."""
        height, width = shape
        draws = rng.random((4, 2))
        lengths = np.array([band(self.config.shift, severity, u) for u in draws[:, 0]]) * np.array([width, height]).min()
        directions = 2 * np.pi * draws[:, 1]
        moves = lengths[:, None] * np.stack([np.cos(directions), np.sin(directions)], axis=1)
        corners = np.array([[0, 0], [width - 1, 0], [width - 1, height - 1], [0, height - 1]], dtype=np.float64)

        def family(factor: float) -> np.ndarray:
            return cv2.getPerspectiveTransform(corners.astype(np.float32), (corners + factor * moves).astype(np.float32))

        return family


class RandomCrop(GeometricCorruption):
    """A size×size crop at a random position, keypoints moved into it.

    The crop starts centred on the keypoints (on the image without them) and moves by the
    `max_shift` band of the severity (pixels, each axis, random sign). It is then clamped so
    every known keypoint stays `margin` pixels inside it and, where the image leaves room and
    `stay_inside_image`, so the crop stays inside the image; where it does not (an image not
    larger than the crop), the part outside is filled with `fill`. Offsets are whole pixels, so
    keypoints move exactly by the offset.
    """

    @dataclass
    class Config(CorruptionConfig):
        size: int = CROP_SIZE
        max_shift: list[float] = field(default_factory=lambda: [16.0, 32.0, 48.0, 64.0, 80.0])
        margin: float = 8.0
        stay_inside_image: bool = True
        fill: int = 0

    def transform(
        self, image: np.ndarray, severity: int, rng: np.random.Generator, keypoints: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The crop and its keypoints."""
        cfg = self.config
        height, width = image.shape[:2]
        draws = rng.random(4)
        known = None if keypoints is None else keypoints[np.isfinite(keypoints).all(axis=1)]
        has_points = known is not None and len(known) > 0
        offsets = []
        for axis, extent in ((0, width), (1, height)):
            low, high = (float(known[:, axis].min()), float(known[:, axis].max())) if has_points else (None, None)
            shift = band(cfg.max_shift, severity, draws[axis]) * (1.0 if draws[axis + 2] < 0.5 else -1.0)
            offsets.append(crop_start(extent, cfg.size, low, high, cfg.margin, shift, cfg.stay_inside_image))
        x0, y0 = offsets
        out = np.full((cfg.size, cfg.size, 3), cfg.fill, dtype=np.uint8)
        sx0, sy0, sx1, sy1 = max(x0, 0), max(y0, 0), min(x0 + cfg.size, width), min(y0 + cfg.size, height)
        if sx1 > sx0 and sy1 > sy0:
            out[sy0 - y0 : sy1 - y0, sx0 - x0 : sx1 - x0] = image[sy0:sy1, sx0:sx1]
        return out, None if keypoints is None else crop_offset(keypoints, (x0, y0))


def crop_start(
    extent: int, size: int, low: float | None, high: float | None, margin: float, shift: float, stay_inside: bool
) -> int:
    """First pixel (along one axis) of a crop of `size` shifted from centred on [low, high]
    (the keypoints' span; the image centre when None), clamped as RandomCrop describes."""
    centre = (extent - 1) / 2.0 if low is None else (low + high) / 2.0
    start = int(round(centre - (size - 1) / 2.0 + shift))
    if low is not None:
        first, last = int(np.ceil(high + margin - (size - 1))), int(np.floor(low - margin))
    else:
        first, last = -(1 << 30), 1 << 30
    if first > last:
        return int(round(centre - (size - 1) / 2.0))
    if stay_inside and max(first, 0) <= min(last, extent - size):
        first, last = max(first, 0), min(last, extent - size)
    return int(min(max(start, first), last))
