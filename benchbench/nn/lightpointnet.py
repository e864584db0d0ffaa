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


SKIP_TAPS: tuple[int, ...] = (8, 3, 1)
"""Encoder layers whose outputs feed the three deconv stages of LightPointNetSkip: block 8 (1/16),
block 3 (1/8) and block 1 (1/4 of the input), one per stage in decoder order."""


class LightPointNetSkip(LightPointNet):
    """LightPointNet with a 1×1 skip from the encoder into each deconv stage (a U-Net-style variant).

    The 8×8 bottleneck of Tab. 2 keeps 32-pixel cells, so the decoder must rebuild a point's
    sub-pixel position from coarse features, and context (where the rail is) competes with the
    edge itself. The skips bring the encoder's 1/16, 1/8 and 1/4 resolution features to the
    matching stage. They start at zero, so a LightPointNet checkpoint grows into this network
    unchanged (`grows_from`) and training decides how much local evidence to use.
    """

    grows_from = LightPointNet

    def __init__(self, points: int = 3, blocks: tuple[BneckSpec, ...] = TAB2_BNECKS,
                 deconv_width: int = 256) -> None:
        super().__init__(points, blocks, deconv_width)
        widths = [STEM_WIDTH, *(spec.out for spec in blocks)]
        self.skips = nn.ModuleList(nn.Conv2d(widths[tap], deconv_width, 1) for tap in SKIP_TAPS)
        for skip in self.skips:
            nn.init.zeros_(skip.weight)
            nn.init.zeros_(skip.bias)

    def heatmaps(self, x: torch.Tensor) -> torch.Tensor:
        taps: dict[int, torch.Tensor] = {}
        for index, layer in enumerate(self.encoder):
            x = layer(x)
            taps[index] = x
        stage = 0
        for index, layer in enumerate(self.head):
            x = layer(x)
            # each deconv stage is (transposed conv, BN, ReLU): the skip joins after its ReLU
            if index % 3 == 2 and stage < len(self.skips):
                x = x + self.skips[stage](taps[SKIP_TAPS[stage]])
                stage += 1
        return x
