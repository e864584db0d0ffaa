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


def convolve(image: np.ndarray, kernel: np.ndarray, reuse: bool = True) -> np.ndarray:
    """The image filtered with an odd-sized non-negative kernel centred on each pixel, as
    cv2.filter2D does (correlation, reflect-101 borders); uint8 in: uint8 out (rounded,
    saturated), float32 in: float32 out; any channel count. reuse=False for kernels that will
    not come again (random directions): their spectra are then not cached."""
    if kernel.size <= DIRECT_TAPS:
        filtered = cv2.filter2D(image.astype(np.float32, copy=False), cv2.CV_32F, kernel, borderType=cv2.BORDER_REFLECT_101)
        return cv2.convertScaleAbs(filtered) if image.dtype == np.uint8 else filtered
    return convolve_dft(image, kernel, reuse)


def convolve_dft(image: np.ndarray, kernel: np.ndarray, reuse: bool = True) -> np.ndarray:
    """convolve() through the DFT, with the kernel's spectrum cached (reuse) or built in scratch."""
    height, width = image.shape[:2]
    half_y, half_x = kernel.shape[0] // 2, kernel.shape[1] // 2
    size = (dft_size(height + 2 * half_y), dft_size(width + 2 * half_x))
    plane, transformed, product, full = scratch(size, "plane", "transformed", "product", "full")
    kernel = np.ascontiguousarray(kernel, dtype=np.float32)
    if reuse:
        spectrum, real = cached_spectrum(kernel.tobytes(), kernel.shape, size)
    else:
        spectrum, real = kernel_spectrum(kernel, size, *scratch(size, "kernel", "spectrum", "real"))
    # Pad all channels at once in the input's own type, then take one plane at a time into
    # reused buffers: on this VM fresh arrays (page faults) and cv2.split cost as much as the DFTs.
    padded = cv2.copyMakeBorder(
        image, half_y, size[0] - height - half_y, half_x, size[1] - width - half_x, cv2.BORDER_REFLECT_101
    )
    padded = padded[..., None] if padded.ndim == 2 else padded
    out = np.empty((height, width, padded.shape[2]), dtype=image.dtype)
    for channel in range(padded.shape[2]):
        np.copyto(plane, padded[..., channel])
        cv2.dft(plane, dst=transformed)
        if real:
            np.multiply(transformed, spectrum, out=product)
        else:
            cv2.mulSpectrums(transformed, spectrum, 0, c=product)
        cv2.idft(product, dst=full, flags=cv2.DFT_SCALE | cv2.DFT_REAL_OUTPUT)
        window = full[half_y : half_y + height, half_x : half_x + width]
        out[..., channel] = cv2.convertScaleAbs(window) if image.dtype == np.uint8 else window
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


def scratch(size: tuple[int, int], *names: str) -> list[np.ndarray]:
    """Named float32 work planes of one size, kept per thread between calls."""
    planes = getattr(_scratch, "planes", None)
    if planes is None:
        planes = _scratch.planes = {}
    return [planes.setdefault((size, name), np.empty(size, dtype=np.float32)) for name in names]


@lru_cache(maxsize=32)
def cached_spectrum(kernel_bytes: bytes, kernel_shape: tuple[int, int], size: tuple[int, int]) -> tuple[np.ndarray, bool]:
    """kernel_spectrum() in fresh arrays, kept for the next call with the same kernel and size."""
    kernel = np.frombuffer(kernel_bytes, dtype=np.float32).reshape(kernel_shape)
    planes = [np.empty(size, dtype=np.float32) for _ in range(3)]
    return kernel_spectrum(kernel, size, *planes)


def kernel_spectrum(
    kernel: np.ndarray, size: tuple[int, int], plane: np.ndarray, spectrum: np.ndarray, real: np.ndarray
) -> tuple[np.ndarray, bool]:
    """Packed (CCS) DFT of the flipped kernel placed with its centre at the origin of a plane of
    `size` (written into the three given planes), and whether it is real.

    A point-symmetric kernel (disk, centred line) has a real spectrum; it is then returned with
    each value repeated in its imaginary slot, so the product with an image spectrum is a plain
    elementwise multiply (five times cheaper than cv2.mulSpectrums).
    """
    flipped = kernel[::-1, ::-1]
    plane.fill(0.0)
    half_y, half_x = kernel.shape[0] // 2, kernel.shape[1] // 2
    rows = np.arange(-half_y, kernel.shape[0] - half_y) % size[0]
    cols = np.arange(-half_x, kernel.shape[1] - half_x) % size[1]
    plane[np.ix_(rows, cols)] = flipped
    cv2.dft(plane, dst=spectrum)
    if not np.allclose(kernel, flipped, rtol=0, atol=1e-7):
        return spectrum, False
    # (a + ib)·K = aK + ibK: a CCS array of ones times the spectrum puts K in both slots.
    plane.fill(1.0)
    cv2.mulSpectrums(plane, spectrum, 0, c=real)
    return real, True
