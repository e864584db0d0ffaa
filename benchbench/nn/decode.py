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
    """Hard argmax: the centre of the highest cell of each map (quantised to the stride).

    With `quarter_offset`, SimpleBaseline's refinement (Xiao et al.'s inference): the point moves a
    quarter of a cell towards the higher of its two neighbours on each axis, where it has both.
    """

    def __init__(self, size: int = 64, stride: int = HEATMAP_STRIDE, quarter_offset: bool = False) -> None:
        super().__init__(size, stride)
        self.stride = stride
        self.quarter_offset = quarter_offset

    def forward(self, heatmaps: torch.Tensor) -> torch.Tensor:
        n, k, h, w = heatmaps.shape
        flat = heatmaps.float().reshape(n, k, h * w)
        index = flat.argmax(dim=-1)
        col = torch.remainder(index, w)
        row = torch.div(index, w, rounding_mode="floor")
        x, y = self.centres[col], self.centres[row]
        if self.quarter_offset:
            def at(offset: int) -> torch.Tensor:
                return torch.gather(flat, -1, (index + offset).clamp(0, h * w - 1)[..., None])[..., 0]

            inner_x = ((col > 0) & (col < w - 1)).to(flat.dtype)
            inner_y = ((row > 0) & (row < h - 1)).to(flat.dtype)
            x = x + 0.25 * self.stride * torch.sign(at(1) - at(-1)) * inner_x
            y = y + 0.25 * self.stride * torch.sign(at(w) - at(-w)) * inner_y
        return torch.stack([x, y], dim=-1)
