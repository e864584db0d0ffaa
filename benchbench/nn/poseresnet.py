"""PoseResNet-50 (SimpleBaseline, Xiao et al.): ResNet-50, three deconv blocks, argmax decoding."""

from __future__ import annotations

import torch
from torch import nn

from benchbench.nn.decode import ArgmaxDecoder
from benchbench.nn.layers import deconv_head
from benchbench.nn.resnet import ResNet50Trunk


class PoseResNet(nn.Module):
    """ResNet-50 → 2048×8×8 → 3 × (deconv 4×4/2, 256) → 1×1 to 3 heatmaps → argmax pixels, refined by a quarter cell."""

    def __init__(self, points: int = 3, deconv_width: int = 256) -> None:
        super().__init__()
        self.backbone = ResNet50Trunk()
        self.head = deconv_head(self.backbone.out_channels, deconv_width, 3, points)
        self.decode = ArgmaxDecoder(quarter_offset=True)

    def heatmaps(self, x: torch.Tensor) -> torch.Tensor:
        """Raw 64×64 heatmaps, trained by cross-entropy of their softmax against Gaussian targets."""
        return self.head(self.backbone(x)[-1])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decode(self.heatmaps(x))
