"""PatchRefinerNet: moves each coarse point by a sub-pixel (dx, dy) read off a full-resolution patch around it.

One convolutional trunk is shared by the three points; a learned embedding of the point type
(P_w, P_r1, P_r2) is added to its first features, so that one network learns what each point
is placed on. The patches are sampled inside the forward (bilinear, at the coarse point's exact
sub-pixel position, gathered from the uint8 crop and normalised as the detectors' inputs), so the
network maps (crops, coarse points) to refined points and exports to ONNX as one graph. With
`context`, a second patch `context` pixels wide, sampled on the same P×P grid (every context/P
pixels), is stacked on the first as three more channels: it shows
the flange's inner face and the rail head's both corners that a small patch cuts off.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import torch
import torch.nn.functional as F
from torch import nn

from benchbench.core.keypoints import POINT_NAMES
from benchbench.core.paths import cache_dir
from benchbench.core.problems import ConfigError, ConfigProblem
from benchbench.nn.detector import MEAN, STD, uint8_normalisation


def trained_refiner_dir(name: str) -> Path:
    """Where `python -m benchbench.train refiner=<name>` writes its checkpoints by default."""
    return cache_dir() / "train" / f"refiner_{name}"


def conv_block(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    """3×3 convolution, batch norm, ReLU."""
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


def sample_taps(patch: int, step: int) -> tuple[list[int], slice, slice]:
    """The pixel offsets from a patch's first sample that its bilinear samples read, and which of them are each
    sample's lower and upper neighbour."""
    if step == 1:
        return list(range(patch + 1)), slice(0, patch), slice(1, patch + 1)
    return [i * step + d for i in range(patch) for d in (0, 1)], slice(0, None, 2), slice(1, None, 2)


def sample_patches(images: torch.Tensor, points: torch.Tensor, patch: int, step: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
    """Bilinear samples (N, K, C, patch, patch) `step` px apart centred on each point (N, K, 2) px of images N×H×W×C,
    zero outside the image, and the weight (N, K, 1, patch, patch) of the samples' pixels that lie inside it.

    Pixel centres are at integer coordinates (benchbench.core.keypoints). The pixels are gathered
    from the image as it is (uint8 crops), so that nothing is computed over the whole crop; the
    weight lets an affine normalisation of the samples give what sampling the normalised image
    would, zeros outside included.
    """
    n, height, width, channels = images.shape
    k = points.shape[1]
    first = points - (patch - 1) / 2 * step
    # a patch's samples lie a whole number of pixels apart: they share one fractional position
    origin = torch.floor(first)
    frac = first - origin
    offsets, lower, upper = sample_taps(patch, step)
    taps = origin[..., None] + torch.tensor(offsets, dtype=points.dtype, device=points.device)  # (N, K, 2, T)
    xs, ys = taps[:, :, 0, None, None, :], taps[:, :, 1, None, :, None]
    inside_x = ((xs >= 0) & (xs <= width - 1)).to(points.dtype)
    inside_y = ((ys >= 0) & (ys <= height - 1)).to(points.dtype)
    first_pixel = (torch.arange(n, device=points.device) * (height * width)).to(points.dtype).reshape(n, 1, 1, 1, 1)
    index = (first_pixel + ys.clamp(0, height - 1) * width + xs.clamp(0, width - 1)).to(torch.int64)[:, :, 0]
    # pixels gathered whole, then turned channels first (N, K, C, T, T) while uint8: every later broadcast runs
    # over whole rows, and the transpose moves bytes, not floats
    gathered = images.reshape(-1, channels)[index].permute(0, 1, 4, 2, 3)
    window = gathered.to(points.dtype) * (inside_y * inside_x)
    fx, fy = frac[..., 0].reshape(n, k, 1, 1, 1), frac[..., 1].reshape(n, k, 1, 1, 1)

    def lerp(values: torch.Tensor, f: torch.Tensor, dim: int) -> torch.Tensor:
        low, high = (values[(slice(None),) * dim + (taken,)] for taken in (lower, upper))
        return low + f * (high - low)

    return lerp(lerp(window, fy, 3), fx, 4), lerp(inside_y, fy, 3) * lerp(inside_x, fx, 4)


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
    """forward(images uint8 N×H×W×3 RGB crops, points N×3×2 px) -> N×3×2 refined points in px; the patches are
    normalised as the detectors' inputs (benchbench.nn.detector.to_input)."""

    takes_crops: ClassVar[bool] = True
    """Its first input is uint8 N×H×W×3 crops, as an ImageInput's (deploy.export traces it so)."""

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
        # not in the state dict: the normalisation is the detectors', not learned
        offset, scale = uint8_normalisation(MEAN, STD)
        self.register_buffer("offset", offset.view(3, 1, 1), persistent=False)
        self.register_buffer("scale", scale.view(3, 1, 1), persistent=False)

    def extra_repr(self) -> str:
        # in the repr, so that an export's cache key (deploy.export.network_hash) tells the points it refines
        return f"moved={self.moved}"

    def sample(self, images: torch.Tensor, points: torch.Tensor, step: int) -> torch.Tensor:
        """The (N·K, 3, patch, patch) normalised patches of samples `step` px apart centred on the points."""
        samples, inside = sample_patches(images, points, self.patch, step)
        normalised = (samples - self.offset * inside) * self.scale
        return normalised.reshape(-1, 3, self.patch, self.patch)

    def patches(self, images: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """The (N·K, C, patch, patch) network input: the full-resolution patch, and the context patch beside it."""
        full = self.sample(images, points, 1)
        if not self.context:
            return full
        # a wide patch sampled every `step` px first averages an odd (centred) area about that wide, so it does not alias
        step = self.context // self.patch
        x = images.permute(0, 3, 1, 2).to(points.dtype)
        smoothed = F.avg_pool2d(x, 2 * (step // 2) + 1, stride=1, padding=step // 2, count_include_pad=False)
        return torch.cat([full, self.sample(smoothed.permute(0, 2, 3, 1).contiguous(), points, step)], dim=1)

    def forward(self, images: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """Refined points (N, 3, 2) px: each moved coarse point plus the offset read off its patch, the others as given."""
        points = points.to(torch.float32)
        moved = list(self.moved)
        chosen = points[:, moved]
        refined = chosen + self.offsets(self.patches(images, chosen), self.moved).reshape(chosen.shape)
        if self.moved == ALL_POINTS:
            return refined
        return torch.stack([refined[:, moved.index(k)] if k in moved else points[:, k] for k in ALL_POINTS], dim=1)
