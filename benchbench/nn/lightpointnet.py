"""LightPointNet (Tab. 2): MobileNetV3-Small-like encoder, three deconv blocks, integral regression."""

from __future__ import annotations

import torch
from torch import nn

from benchbench.nn.decode import IntegralDecoder
from benchbench.nn.layers import BneckSpec, Bottleneck, conv_bn_act, deconv_head

TAB2_BNECKS: tuple[BneckSpec, ...] = (
    # kernel, exp size, filters, SE, NL, stride — blocks 1..11 of Tab. 2
    BneckSpec(3, 16, 16, False, "RE", 2),
    BneckSpec(3, 72, 24, True, "RE", 2),
    BneckSpec(3, 88, 24, False, "RE", 1),
    BneckSpec(5, 96, 40, False, "HS", 2),
    BneckSpec(5, 240, 40, True, "HS", 1),
    BneckSpec(5, 240, 40, True, "HS", 1),
    BneckSpec(5, 120, 48, True, "HS", 1),
    BneckSpec(5, 144, 48, True, "HS", 1),
    BneckSpec(5, 192, 64, True, "HS", 2),
    BneckSpec(5, 384, 64, True, "HS", 1),
    BneckSpec(5, 384, 64, True, "HS", 1),
)
"""Encoder blocks 1–11 of Tab. 2 (SE in block 2, as the table says; the public code differs)."""

STEM_WIDTH = 16
"""Filters of block 0 (3×3 stride-2 conv, hard swish)."""


class LightPointNet(nn.Module):
    """Encoder (Tab. 2 blocks 0–11) → decoder (blocks 12–15) → soft-argmax to (N, 3, 2) pixels."""

    def __init__(self, points: int = 3, blocks: tuple[BneckSpec, ...] = TAB2_BNECKS,
                 deconv_width: int = 256) -> None:
        super().__init__()
        layers: list[nn.Module] = [conv_bn_act(3, STEM_WIDTH, 3, 2, act="HS")]
        width = STEM_WIDTH
        for spec in blocks:
            layers.append(Bottleneck(width, spec))
            width = spec.out
        self.encoder = nn.Sequential(*layers)
        self.head = deconv_head(width, deconv_width, 3, points)
        self.decode = IntegralDecoder()

    def heatmaps(self, x: torch.Tensor) -> torch.Tensor:
        """Raw 64×64 heatmaps (logits) of the three points."""
        return self.head(self.encoder(x))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decode(self.heatmaps(x))
