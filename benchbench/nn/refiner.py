"""PatchRefinerNet: moves each coarse point by a sub-pixel (dx, dy) read off a full-resolution patch around it.

One convolutional trunk is shared by the three points; a learned embedding of the point type
(P_w, P_r1, P_r2) is added to its first features, so that one network learns what each point
is placed on. The patches are sampled inside the forward (bilinear, at the coarse point's exact
sub-pixel position), so the network maps (normalised crops, coarse points) to refined points and
exports to ONNX as one graph. With `context`, a second patch `context` pixels wide, sampled on the
same P×P grid (every context/P pixels), is stacked on the first as three more channels: it shows
the flange's inner face and the rail head's both corners that a small patch cuts off.
"""

from __future__ import annotations

from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from benchbench.core.keypoints import POINT_NAMES
from benchbench.core.paths import cache_dir
from benchbench.core.problems import ConfigError, ConfigProblem


def trained_refiner_dir(name: str) -> Path:
    """Where `python -m benchbench.train refiner=<name>` writes its checkpoints by default."""
    return cache_dir() / "train" / f"refiner_{name}"


def conv_block(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    """3×3 convolution, batch norm, ReLU."""
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


def patch_grid(points: torch.Tensor, patch: int, height: int, width: int, step: float = 1.0) -> torch.Tensor:
    """grid_sample grid (N·K, patch, patch, 2) of patch×patch samples `step` px apart centred on each point (N, K, 2) px.

    Pixel centres are at integer coordinates (benchbench.core.keypoints), so pixel x lies at
    (2x + 1) / width − 1 in grid_sample's align_corners=False coordinates.
    """
    steps = (torch.arange(patch, dtype=points.dtype, device=points.device) - (patch - 1) / 2) * step
    centres = points.reshape(-1, 1, 1, 2)
    gx = (centres[..., 0] + steps.view(1, 1, patch)).expand(-1, patch, patch)
    gy = (centres[..., 1] + steps.view(1, patch, 1)).expand(-1, patch, patch)
    return torch.stack(((2 * gx + 1) / width - 1, (2 * gy + 1) / height - 1), dim=-1)


ALL_POINTS: tuple[int, ...] = tuple(range(len(POINT_NAMES)))
"""Indices of P_w, P_r1, P_r2: every point refined."""


class PatchOffsets(nn.Module):
    """forward(patches (N·K)×C×P×P of K kinds of point per crop) -> (N·K)×2 offsets (dx, dy) in px."""

    def __init__(self, patch: int, width: int, hidden: int, channels: int = 3) -> None:
        super().__init__()
        if patch % 8:
            raise ConfigError([ConfigProblem("patch", patch, "a multiple of 8")])
        self.stem = conv_block(channels, width // 2)
        self.point_embedding = nn.Embedding(len(POINT_NAMES), width // 2)
        # three stride-2 stages: the head sees a (patch/8)² map, which keeps where in the patch an edge lies
        self.trunk = nn.Sequential(
            conv_block(width // 2, width // 2, 2), conv_block(width // 2, width),
            conv_block(width, width, 2), conv_block(width, 2 * width),
            conv_block(2 * width, 2 * width, 2),
        )
        self.head = nn.Sequential(
            nn.Flatten(), nn.Linear(2 * width * (patch // 8) ** 2, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, 2),
        )
        # start as the identity: the coarse points unchanged
        nn.init.zeros_(self.head[-1].weight)
        nn.init.zeros_(self.head[-1].bias)

    def forward(self, patches: torch.Tensor, kinds: tuple[int, ...] = ALL_POINTS) -> torch.Tensor:
        """Offsets of the points the patches are centred on: per crop one patch of each point in `kinds` (indices into
        P_w, P_r1, P_r2), in that order."""
        index = torch.tensor(kinds, device=patches.device).repeat(patches.shape[0] // len(kinds))
        features = self.stem(patches) + self.point_embedding(index)[:, :, None, None]
        return self.head(self.trunk(features))


class PatchRefinerNet(nn.Module):
    """forward(x N×3×H×W normalised crops, points N×3×2 px) -> N×3×2 refined points in px."""

    def __init__(self, patch: int = 48, width: int = 32, hidden: int = 128, context: int = 0) -> None:
        super().__init__()
        if context and context % patch:
            raise ConfigError([ConfigProblem("context", context, f"0 or a multiple of patch ({patch})")])
        self.patch = patch
        self.context = context
        self.channels = 6 if context else 3
        self.offsets = PatchOffsets(patch, width, hidden, self.channels)
        self.moved: tuple[int, ...] = ALL_POINTS
        """The points forward refines (indices into P_w, P_r1, P_r2); the others pass through, and cost nothing."""

    def extra_repr(self) -> str:
        # in the repr, so that an export's cache key (deploy.export.network_hash) tells the points it refines
        return f"moved={self.moved}"

    def sample(self, x: torch.Tensor, points: torch.Tensor, step: float) -> torch.Tensor:
        """The (N·K, 3, patch, patch) patches of samples `step` px apart centred on the points."""
        n, k = points.shape[:2]
        height, width = x.shape[-2:]
        grid = patch_grid(points, self.patch, height, width, step).reshape(n, k * self.patch, self.patch, 2)
        sampled = F.grid_sample(x, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
        # (N, 3, K·P, P) -> (N·K, 3, P, P)
        return sampled.reshape(n, 3, k, self.patch, self.patch).transpose(1, 2).reshape(n * k, 3, self.patch, self.patch)

    def patches(self, x: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """The (N·K, C, patch, patch) network input: the full-resolution patch, and the context patch beside it."""
        full = self.sample(x, points, 1.0)
        if not self.context:
            return full
        # a wide patch sampled every `step` px first averages an odd (centred) area about that wide, so it does not alias
        step = self.context // self.patch
        smoothed = F.avg_pool2d(x, 2 * (step // 2) + 1, stride=1, padding=step // 2, count_include_pad=False)
        return torch.cat([full, self.sample(smoothed, points, float(step))], dim=1)

    def forward(self, x: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """Refined points (N, 3, 2) px: each moved coarse point plus the offset read off its patch, the others as given."""
        points = points.to(x.dtype)
        moved = list(self.moved)
        chosen = points[:, moved]
        refined = chosen + self.offsets(self.patches(x, chosen), self.moved).reshape(chosen.shape)
        if self.moved == ALL_POINTS:
            return refined
        return torch.stack([refined[:, moved.index(k)] if k in moved else points[:, k] for k in ALL_POINTS], dim=1)
