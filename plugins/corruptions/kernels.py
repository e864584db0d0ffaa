"""Point spread functions and a fast convolution of uint8 RGB images with them."""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

DIRECT_TAPS = 121
"""Kernels with at most this many taps are applied directly (cv2.filter2D), larger ones by DFT:
measured crossover on 256×256×3 float32 (11×11 direct 0.8 ms; 15×15 direct 4.8 ms, DFT 0.9 ms)."""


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
    kernel = np.zeros((2 * half + 1, 2 * half + 1), dtype=np.float64)
    x, y = xs + half, ys + half
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    for dy, dx, share in ((0, 0, (1 - fx) * (1 - fy)), (0, 1, fx * (1 - fy)), (1, 0, (1 - fx) * fy), (1, 1, fx * fy)):
        np.add.at(kernel, (y0 + dy, x0 + dx), weights * share)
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
    size_y = cv2.getOptimalDFTSize(height + 2 * half_y)
    size_x = cv2.getOptimalDFTSize(width + 2 * half_x)
    padded = cv2.copyMakeBorder(
        image, half_y, size_y - height - half_y, half_x, size_x - width - half_x, cv2.BORDER_REFLECT_101
    )
    spectrum = kernel_spectrum(np.ascontiguousarray(kernel, dtype=np.float32).tobytes(), kernel.shape, (size_y, size_x))
    planes = [padded] if padded.ndim == 2 else cv2.split(padded)
    out = []
    for plane in planes:
        product = cv2.mulSpectrums(cv2.dft(plane), spectrum, 0)
        full = cv2.idft(product, flags=cv2.DFT_SCALE | cv2.DFT_REAL_OUTPUT)
        out.append(full[half_y : half_y + height, half_x : half_x + width])
    return out[0] if padded.ndim == 2 else cv2.merge(out)


@lru_cache(maxsize=64)
def kernel_spectrum(kernel_bytes: bytes, kernel_shape: tuple[int, int], size: tuple[int, int]) -> np.ndarray:
    """Packed DFT of the flipped kernel placed with its centre at the origin of a size-sized plane."""
    kernel = np.frombuffer(kernel_bytes, dtype=np.float32).reshape(kernel_shape)[::-1, ::-1]
    plane = np.zeros(size, dtype=np.float32)
    plane[: kernel_shape[0], : kernel_shape[1]] = kernel
    plane = np.roll(plane, (-(kernel_shape[0] // 2), -(kernel_shape[1] // 2)), axis=(0, 1))
    return cv2.dft(plane)


def to_uint8(image: np.ndarray) -> np.ndarray:
    """Round and saturate a float image to uint8."""
    return cv2.convertScaleAbs(image) if image.min() >= 0 else np.clip(np.rint(image), 0, 255).astype(np.uint8)
