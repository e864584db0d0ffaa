"""Heatmaps → points in input pixels: integral regression (soft-argmax) and argmax.

Both map heatmap cells to pixels with `benchbench.core.keypoints.cell_to_pixel` (cell u of a
stride-4 map is centred at pixel 4u + 1.5), precomputed as a buffer so the decode is part of
the exported graph.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from benchbench.core.keypoints import HEATMAP_STRIDE, cell_to_pixel


class _CellCentres(nn.Module):
    """Holds the pixel coordinate of every heatmap column/row centre."""

    def __init__(self, size: int, stride: int) -> None:
        super().__init__()
        centres = np.asarray(cell_to_pixel(np.arange(size), stride), dtype=np.float32)
        self.register_buffer("centres", torch.from_numpy(centres), persistent=False)
        self.size = size


class IntegralDecoder(_CellCentres):
    """Soft-argmax: softmax over all cells of each map (no temperature), expected pixel (x, y)."""

    def __init__(self, size: int = 64, stride: int = HEATMAP_STRIDE) -> None:
        super().__init__(size, stride)

    def forward(self, heatmaps: torch.Tensor) -> torch.Tensor:
        n, k, h, w = heatmaps.shape
        prob = torch.softmax(heatmaps.float().reshape(n, k, h * w), dim=-1).reshape(n, k, h, w)
        x = (prob.sum(dim=2) * self.centres[:w]).sum(dim=-1)
        y = (prob.sum(dim=3) * self.centres[:h]).sum(dim=-1)
        return torch.stack([x, y], dim=-1)


class ArgmaxDecoder(_CellCentres):
    """Hard argmax: the centre of the highest cell of each map (quantised to the stride)."""

    def __init__(self, size: int = 64, stride: int = HEATMAP_STRIDE) -> None:
        super().__init__(size, stride)

    def forward(self, heatmaps: torch.Tensor) -> torch.Tensor:
        n, k, h, w = heatmaps.shape
        index = heatmaps.reshape(n, k, h * w).argmax(dim=-1)
        col = torch.remainder(index, w)
        row = torch.div(index, w, rounding_mode="floor")
        return torch.stack([self.centres[col], self.centres[row]], dim=-1)
