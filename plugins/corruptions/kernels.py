"""Point spread functions and a fast convolution of uint8 RGB images with them."""

from __future__ import annotations

import threading
from functools import lru_cache

import cv2
import numpy as np

DIRECT_TAPS = 121
"""Kernels with at most this many taps (11×11) are applied directly by cv2.filter2D, larger ones
by our DFT. Measured on 256×256×3 float32 here: direct 11×11 0.7 ms; above 11×11 filter2D
switches to its own DFT at 4 ms or more; our DFT with a cached kernel spectrum about 1.2 ms."""


def disk_kernel(radius: float, supersample: int = 8) -> np.ndarray:
    """Uniform disk PSF of the given radius (paper eq. 10), anti-aliased by pixel coverage, sum 1."""
    half = int(np.ceil(radius))
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    grid = (np.arange(-half, half + 1)[:, None] + offsets[None, :]).ravel()
    inside = (grid[:, None] ** 2 + grid[None, :] ** 2) <= radius**2
    size = 2 * half + 1
    coverage = inside.reshape(size, supersample, size, supersample).mean(axis=(1, 3))
    return (coverage / coverage.sum()).astype(np.float32)


def line_kernel(length: float, angle_deg: float, sigma: float | None = None, centred: bool = True) -> np.ndarray:
    """Linear motion PSF (paper eq. 12) of a given length and direction, sum 1.

    centred=True spreads the line symmetrically about the pixel, so the blur does not shift the
    image (keypoints stay where they are); centred=False draws it from the pixel onwards (streaks).
    sigma weights the samples by a Gaussian of the distance from the start (ImageMagick-style
    motion blur), None weights them evenly.
    """
    steps = max(2, int(np.ceil(4 * length)))
    distance = np.linspace(0.0, float(length), steps)
    weights = np.ones(steps) if sigma is None else np.exp(-0.5 * (distance / sigma) ** 2)
    along = distance - length / 2 if centred else distance
    theta = np.deg2rad(angle_deg)
    xs, ys = along * np.cos(theta), -along * np.sin(theta)
    half = int(np.ceil(np.max(np.abs(np.concatenate([xs, ys]))))) + 1
    side = 2 * half + 1
    x, y = xs + half, ys + half
    x0, y0 = np.floor(x).astype(np.intp), np.floor(y).astype(np.intp)
    fx, fy = x - x0, y - y0
    # Bilinear splatting of the samples: each spreads over its four neighbouring taps.
    index = np.concatenate([y0 * side + x0, y0 * side + x0 + 1, (y0 + 1) * side + x0, (y0 + 1) * side + x0 + 1])
    share = np.concatenate([(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy]) * np.tile(weights, 4)
    kernel = np.bincount(index, weights=share, minlength=side * side).reshape(side, side)
    return trim(kernel / kernel.sum()).astype(np.float32)


def trim(kernel: np.ndarray) -> np.ndarray:
    """The kernel without all-zero outer rows and columns, cut symmetrically to keep its centre."""
    rows = np.flatnonzero(kernel.any(axis=1))
    cols = np.flatnonzero(kernel.any(axis=0))
    cy, cx = kernel.shape[0] // 2, kernel.shape[1] // 2
    hy = max(cy - rows[0], rows[-1] - cy)
    hx = max(cx - cols[0], cols[-1] - cx)
    return kernel[cy - hy : cy + hy + 1, cx - hx : cx + hx + 1]


def convolve(image: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """The image filtered with an odd-sized kernel centred on each pixel, as cv2.filter2D does
    (correlation, reflect-101 borders), any dtype and channel count in, float32 out."""
    source = image.astype(np.float32, copy=False)
    if kernel.size <= DIRECT_TAPS:
        return cv2.filter2D(source, cv2.CV_32F, kernel, borderType=cv2.BORDER_REFLECT_101)
    return convolve_dft(source, kernel)


def convolve_dft(image: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """convolve() through the DFT: the kernel's spectrum is cached per kernel and padded size."""
    height, width = image.shape[:2]
    half_y, half_x = kernel.shape[0] // 2, kernel.shape[1] // 2
    size = (dft_size(height + 2 * half_y), dft_size(width + 2 * half_x))
    spectrum = kernel_spectrum(np.ascontiguousarray(kernel, dtype=np.float32).tobytes(), kernel.shape, size)
    padded, transformed, product, full = scratch(size)
    planes = image[..., None] if image.ndim == 2 else image
    out = np.empty(planes.shape, dtype=np.float32)
    for channel in range(planes.shape[2]):
        # Channel by channel from numpy views into reused buffers: cv2.split and fresh
        # page-faulted arrays cost as much as the transforms themselves.
        cv2.copyMakeBorder(
            np.ascontiguousarray(planes[..., channel]),
            half_y, size[0] - height - half_y, half_x, size[1] - width - half_x, cv2.BORDER_REFLECT_101, dst=padded,
        )
        cv2.dft(padded, dst=transformed)
        cv2.mulSpectrums(transformed, spectrum, 0, c=product)
        cv2.idft(product, dst=full, flags=cv2.DFT_SCALE | cv2.DFT_REAL_OUTPUT)
        out[..., channel] = full[half_y : half_y + height, half_x : half_x + width]
    return out[..., 0] if image.ndim == 2 else out


def dft_size(length: int) -> int:
    """The transform length to pad to: the smallest multiple of 32 with no prime factor above 5
    that holds `length` (here 288 takes 0.10 ms, where cv2.getOptimalDFTSize's 270 takes 0.13)."""
    size = 32 * -(-length // 32)
    while not smooth(size // 32):
        size += 32
    return size


def smooth(number: int) -> bool:
    """Whether a positive integer has no prime factor above 5."""
    for prime in (2, 3, 5):
        while number % prime == 0:
            number //= prime
    return number == 1


_scratch = threading.local()


def scratch(size: tuple[int, int]) -> list[np.ndarray]:
    """Four float32 work planes of one size, kept per thread between calls."""
    planes = getattr(_scratch, "planes", {})
    _scratch.planes = planes
    if size not in planes:
        planes[size] = [np.empty(size, dtype=np.float32) for _ in range(4)]
    return planes[size]


@lru_cache(maxsize=64)
def kernel_spectrum(kernel_bytes: bytes, kernel_shape: tuple[int, int], size: tuple[int, int]) -> np.ndarray:
    """Packed DFT of the flipped kernel placed with its centre at the origin of a size-sized plane."""
    kernel = np.frombuffer(kernel_bytes, dtype=np.float32).reshape(kernel_shape)[::-1, ::-1]
    plane = np.zeros(size, dtype=np.float32)
    half_y, half_x = kernel_shape[0] // 2, kernel_shape[1] // 2
    rows = np.arange(-half_y, kernel_shape[0] - half_y) % size[0]
    cols = np.arange(-half_x, kernel_shape[1] - half_x) % size[1]
    plane[np.ix_(rows, cols)] = kernel
    return cv2.dft(plane)


def to_uint8(image: np.ndarray) -> np.ndarray:
    """Round and saturate a float image to uint8."""
    return cv2.convertScaleAbs(image) if image.min() >= 0 else np.clip(np.rint(image), 0, 255).astype(np.uint8)
