"""ResNet-50 trunk (He et al.), written here because torchvision is not a dependency."""

from __future__ import annotations

import torch
from torch import nn

from benchbench.nn.layers import conv_bn_act

RESNET50_STAGES: tuple[tuple[int, int, int], ...] = ((64, 3, 1), (128, 4, 2), (256, 6, 2), (512, 3, 2))
"""(bottleneck width, blocks, stride) of stages 1–4; outputs are 4× the width."""

EXPANSION = 4


class ResidualBottleneck(nn.Module):
    """1×1 reduce → 3×3 (stride here, as torchvision's v1.5) → 1×1 expand, plus projection shortcut."""

    def __init__(self, cin: int, width: int, stride: int) -> None:
        super().__init__()
        cout = width * EXPANSION
        self.body = nn.Sequential(
            conv_bn_act(cin, width, 1),
            conv_bn_act(width, width, 3, stride),
            conv_bn_act(width, cout, 1, act=None),
        )
        self.shortcut = (
            conv_bn_act(cin, cout, 1, stride, act=None, padding=0)
            if stride != 1 or cin != cout else nn.Identity()
        )
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.relu(self.body(x) + self.shortcut(x))


def resnet_stage(cin: int, width: int, blocks: int, stride: int) -> nn.Sequential:
    """One ResNet stage: `blocks` bottlenecks, the first one striding and projecting."""
    layers = [ResidualBottleneck(cin, width, stride)]
    layers += [ResidualBottleneck(width * EXPANSION, width, 1) for _ in range(blocks - 1)]
    return nn.Sequential(*layers)


class ResNet50Trunk(nn.Module):
    """7×7/2 stem, 3×3/2 max pool, stages 1–4: 3×256×256 → 2048×8×8; returns every stage's output."""

    def __init__(self) -> None:
        super().__init__()
        self.stem = nn.Sequential(conv_bn_act(3, 64, 7, 2), nn.MaxPool2d(3, 2, 1))
        stages = []
        cin = 64
        for width, blocks, stride in RESNET50_STAGES:
            stages.append(resnet_stage(cin, width, blocks, stride))
            cin = width * EXPANSION
        self.stages = nn.ModuleList(stages)
        self.out_channels = cin

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        feats = []
        x = self.stem(x)
        for stage in self.stages:
            x = stage(x)
            feats.append(x)
        return feats
