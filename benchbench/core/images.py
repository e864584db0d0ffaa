"""What a frame is: an H×W×3 uint8 RGB array, or a raw I420 buffer from a machine-vision camera converted on demand.

An I420 frame of W×H is an (H·3/2)×W uint8 buffer: the H×W luma plane, then the U and V planes at
half resolution (H/2 × W/2 each). Each chroma sample covers a 2×2 block of pixels, so a box with
even x, y, w and h owns whole blocks, and converting just its pixels gives exactly the box of the
whole frame's conversion, at the cost of the box instead of the frame.

A dataset's `Sample.image` is a Frame. The runner crops a full frame to its RoI box, converting a raw
camera frame only inside the box; corruptions, the detector, the refiner and the tracker take
RGB arrays only.
"""

from __future__ import annotations

import cv2
import numpy as np

Box = tuple[int, int, int, int]
"""(x, y, w, h) of a box in pixels of the full frame."""


class I420Frame:
    """One raw I420 frame; `shape` is the RGB frame's (H, W, 3), `region(box)` converts only a box of it."""

    def __init__(self, buffer: np.ndarray) -> None:
        rows, width = buffer.shape
        if buffer.dtype != np.uint8 or rows % 3 or width % 2:
            raise ValueError(f"an I420 buffer is uint8 (H·3/2)×W with H and W even, got {buffer.dtype} {buffer.shape}")
        self.buffer = buffer
        self.shape = (rows * 2 // 3, width, 3)

    def rgb(self) -> np.ndarray:
        """The whole frame as H×W×3 uint8 RGB."""
        return cv2.cvtColor(self.buffer, cv2.COLOR_YUV2RGB_I420)

    def region(self, box: Box) -> np.ndarray:
        """The h×w×3 uint8 RGB pixels of box (x, y, w, h), all even, converting only those pixels."""
        x, y, w, h = (int(v) for v in box)
        height, width = self.shape[:2]
        if any(v % 2 for v in (x, y, w, h)) or w <= 0 or h <= 0 or x < 0 or y < 0 or x + w > width or y + h > height:
            raise ValueError(f"box {(x, y, w, h)} must have even x, y, w, h and lie inside the {width}×{height} frame")
        chroma = self.buffer[height:].reshape(2, height // 2, width // 2)
        packed = np.empty((h * 3 // 2, w), np.uint8)
        packed[:h] = self.buffer[y : y + h, x : x + w]
        packed[h:].reshape(2, h // 2, w // 2)[:] = chroma[:, y // 2 : (y + h) // 2, x // 2 : (x + w) // 2]
        return cv2.cvtColor(packed, cv2.COLOR_YUV2RGB_I420)


Frame = np.ndarray | I420Frame
"""One frame as a dataset yields it: H×W×3 uint8 RGB, or a raw I420 camera buffer (`shape` is the RGB frame's)."""


def crop_image(image: Frame, box: Box) -> np.ndarray:
    """The RGB pixels of a box of a frame as a contiguous copy (of a raw camera frame, converting only the box)."""
    if isinstance(image, I420Frame):
        return image.region(box)
    x, y, w, h = box
    return np.ascontiguousarray(image[y : y + h, x : x + w])
