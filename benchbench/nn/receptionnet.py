"""ReceptionNet (Luvizon et al.) as the paper's baseline: Inception-v4 stem, one reception block,
a 4×4 stride-4 transposed conv to 64×64 heatmaps, integral regression."""

from __future__ import annotations

import torch
from torch import nn

from benchbench.nn.decode import IntegralDecoder
from benchbench.nn.layers import conv_bn_act


DECONV_WIDTH = 312
"""Channels of the 4×4/4 transposed conv. The public code's exact widths are not in the paper;
this one brings the network to Tab. 5's 5.97 M parameters (within 0.4%)."""


class InceptionV4Stem(nn.Module):
    """Szegedy et al.'s Inception-v4 stem with valid padding: 3×256×256 → 384×29×29."""

    def __init__(self) -> None:
        super().__init__()
        self.convs = nn.Sequential(
            conv_bn_act(3, 32, 3, 2, padding=0),
            conv_bn_act(32, 32, 3, padding=0),
            conv_bn_act(32, 64, 3),
        )
        self.pool1 = nn.MaxPool2d(3, 2)
        self.conv1 = conv_bn_act(64, 96, 3, 2, padding=0)
        self.branch_a = nn.Sequential(conv_bn_act(160, 64, 1), conv_bn_act(64, 96, 3, padding=0))
        self.branch_b = nn.Sequential(
            conv_bn_act(160, 64, 1),
            nn.Sequential(nn.Conv2d(64, 64, (7, 1), padding=(3, 0), bias=False), nn.BatchNorm2d(64), nn.ReLU(True)),
            nn.Sequential(nn.Conv2d(64, 64, (1, 7), padding=(0, 3), bias=False), nn.BatchNorm2d(64), nn.ReLU(True)),
            conv_bn_act(64, 96, 3, padding=0),
        )
        self.conv2 = conv_bn_act(192, 192, 3, 2, padding=0)
        self.pool2 = nn.MaxPool2d(3, 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.convs(x)
        x = torch.cat([self.pool1(x), self.conv1(x)], dim=1)
        x = torch.cat([self.branch_a(x), self.branch_b(x)], dim=1)
        return torch.cat([self.conv2(x), self.pool2(x)], dim=1)


class SepConvResidual(nn.Module):
    """Depthwise-separable residual unit: (1×1 reduce) → depthwise k×k → 1×1, plus (projected) identity."""

    def __init__(self, cin: int, cout: int, kernel: int = 3) -> None:
        super().__init__()
        self.shortcut = nn.Identity() if cin == cout else conv_bn_act(cin, cout, 1)
        self.reduce = conv_bn_act(cin, cout, 1) if cout < cin else nn.Identity()
        mid = min(cin, cout)
        self.sep = nn.Sequential(
            conv_bn_act(mid, mid, kernel, groups=mid, act=None),
            conv_bn_act(mid, cout, 1),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.shortcut(x) + self.sep(self.reduce(x))


class ReceptionBlock(nn.Module):
    """Three branches — full resolution, ½ and ¼ — of separable residual units, merged by upsampling."""

    def __init__(self, width: int) -> None:
        super().__init__()
        half = width // 2
        self.full = SepConvResidual(width, width)
        self.down = nn.Sequential(nn.MaxPool2d(2), conv_bn_act(width, half, 1), SepConvResidual(half, half))
        self.mid = SepConvResidual(half, half)
        self.low = nn.Sequential(nn.MaxPool2d(2), *[SepConvResidual(half, half) for _ in range(3)])
        self.merge = SepConvResidual(half, width)
        self.up = nn.Upsample(scale_factor=2, mode="nearest")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        low1 = self.down(x)
        merged = self.mid(low1) + self.up(self.low(low1))
        return self.full(x) + self.up(self.merge(merged))


class ReceptionNet(nn.Module):
    """Stem → 3×3/2 conv to 512×16×16 → reception block → deconv 4×4/4 → 1×1 to 3 heatmaps → soft-argmax."""

    def __init__(self, points: int = 3, width: int = 512, deconv_width: int = DECONV_WIDTH) -> None:
        super().__init__()
        self.stem = InceptionV4Stem()
        self.reduce = conv_bn_act(384, width, 3, 2, padding=2)
        self.block = ReceptionBlock(width)
        self.head = nn.Sequential(
            nn.ConvTranspose2d(width, deconv_width, 4, 4, bias=False),
            nn.BatchNorm2d(deconv_width),
            nn.ReLU(inplace=True),
            nn.Conv2d(deconv_width, points, 1),
        )
        self.decode = IntegralDecoder()

    def heatmaps(self, x: torch.Tensor) -> torch.Tensor:
        """Raw 64×64 heatmaps (logits)."""
        return self.head(self.block(self.reduce(self.stem(x))))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decode(self.heatmaps(x))
