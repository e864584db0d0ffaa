"""Preprocessing folded into a network: uint8 N×H×W×3 RGB crops in, the per-channel normalisation its first ops.

(x / 255 − mean) / std becomes (x − 255·mean) · 1 / (255·std) on the cast image: in ONNX Runtime a
Transpose, Cast, Sub and Mul of ~0.2 ms together at 256×256, where to_input on the host takes
~0.8 ms (float copies and a transpose in numpy). Folding the scale into the first convolution would
save only the Mul (~0.03 ms) and needs the network's structure; folding the mean too would change
the result at the borders, where the convolution pads the normalised image with zeros.
"""

from __future__ import annotations

from typing import ClassVar, Sequence

import numpy as np
import torch
from torch import nn

from benchbench.nn.detector import uint8_normalisation


class ImageInput(nn.Module):
    """A network that takes uint8 N×H×W×3 RGB crops and normalises them as the wrapped network was trained on."""

    takes_crops: ClassVar[bool] = True
    """Its first input is uint8 N×H×W×3 crops (deploy.export traces it with example())."""

    def __init__(self, network: nn.Module, mean: Sequence[float], std: Sequence[float],
                 memory_format: torch.memory_format = torch.contiguous_format) -> None:
        super().__init__()
        self.network = network
        self.memory_format = memory_format
        offset, scale = uint8_normalisation(mean, std)
        self.register_buffer("offset", offset.view(1, 3, 1, 1))
        self.register_buffer("scale", scale.view(1, 3, 1, 1))

    def forward(self, images: torch.Tensor, *extra: torch.Tensor) -> torch.Tensor:
        """The wrapped network on the normalised crops, and on any further inputs it takes (a refiner's points)."""
        # transposed while still uint8: a quarter of the bytes of the float image
        x = images.permute(0, 3, 1, 2).float()
        return self.network(((x - self.offset) * self.scale).contiguous(memory_format=self.memory_format), *extra)

    @staticmethod
    def example(input_size: tuple[int, int]) -> torch.Tensor:
        """A blank batch of one crop of input_size (W, H), as export traces it."""
        width, height = input_size
        return torch.zeros(1, height, width, 3, dtype=torch.uint8)


def image_batch(images: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """uint8 N×H×W×3 crops at size (W, H) as one contiguous array, an ImageInput network's input; ValueError otherwise."""
    images = np.asarray(images)
    width, height = size
    if images.ndim != 4 or images.shape[1:] != (height, width, 3) or images.dtype != np.uint8:
        raise ValueError(f"expected uint8 N×{height}×{width}×3 crops, got a {images.dtype} array of shape {images.shape}")
    return np.ascontiguousarray(images)
