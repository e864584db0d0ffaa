"""Building blocks of the point-detection networks: activations, SE, bottleneck, deconv head."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn


class HardSwish(nn.Module):
    """Hard swish, eq. (1): x · ReLU6(x + 3) / 6."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # one fused op in eager PyTorch and one HardSwish node in ONNX, instead of four elementwise passes
        return nn.functional.hardswish(x)


class HardSigmoid(nn.Module):
    """Hard sigmoid, ReLU6(x + 3) / 6.

    Eq. (3) of the paper omits the division by 6; without it the gate would range over [0, 6]
    instead of [0, 1], which is not a sigmoid, so the MobileNetV3 definition is kept.
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return nn.functional.hardsigmoid(x)


def activation(kind: str) -> nn.Module:
    """The non-linearity named in Tab. 2's NL column: 'RE' (ReLU) or 'HS' (hard swish)."""
    if kind == "RE":
        return nn.ReLU(inplace=True)
    if kind == "HS":
        return HardSwish()
    raise ValueError(f"unknown activation {kind!r}; expected 'RE' or 'HS'")


class SqueezeExcite(nn.Module):
    """Squeeze-and-excite with a hard-sigmoid gate (reduction 4, as MobileNetV3)."""

    def __init__(self, channels: int, reduction: int = 4) -> None:
        super().__init__()
        hidden = channels // reduction
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.reduce = nn.Conv2d(channels, hidden, 1)
        self.relu = nn.ReLU(inplace=True)
        self.expand = nn.Conv2d(hidden, channels, 1)
        self.gate = HardSigmoid()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        scale = self.gate(self.expand(self.relu(self.reduce(self.pool(x)))))
        return x * scale


def conv_bn_act(cin: int, cout: int, kernel: int, stride: int = 1, act: str | None = "RE",
                groups: int = 1, padding: int | None = None) -> nn.Sequential:
    """Conv (no bias) → BN → optional activation; 'same'-style padding by default."""
    pad = kernel // 2 if padding is None else padding
    layers: list[nn.Module] = [
        nn.Conv2d(cin, cout, kernel, stride, pad, groups=groups, bias=False),
        nn.BatchNorm2d(cout),
    ]
    if act is not None:
        layers.append(activation(act))
    return nn.Sequential(*layers)


@dataclass(frozen=True)
class BneckSpec:
    """One row of Tab. 2 for a bottleneck: kernel, expansion width, output width, SE, NL, stride."""

    kernel: int
    exp: int
    out: int
    se: bool
    nl: str
    stride: int


class Bottleneck(nn.Module):
    """MobileNetV3 inverted residual: 1×1 expand → k×k depthwise (→ SE) → 1×1 linear projection."""

    def __init__(self, cin: int, spec: BneckSpec) -> None:
        super().__init__()
        self.expand = conv_bn_act(cin, spec.exp, 1, act=spec.nl)
        self.depthwise = conv_bn_act(spec.exp, spec.exp, spec.kernel, spec.stride, act=None, groups=spec.exp)
        self.se = SqueezeExcite(spec.exp) if spec.se else nn.Identity()
        self.act = activation(spec.nl)
        self.project = conv_bn_act(spec.exp, spec.out, 1, act=None)
        self.residual = spec.stride == 1 and cin == spec.out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.project(self.act(self.se(self.depthwise(self.expand(x)))))
        return x + y if self.residual else y


def deconv_head(cin: int, width: int = 256, stages: int = 3, points: int = 3) -> nn.Sequential:
    """SimpleBaseline decoder: `stages` × (4×4 stride-2 transposed conv → BN → ReLU), then 1×1 to heatmaps."""
    layers: list[nn.Module] = []
    for i in range(stages):
        layers += [
            nn.ConvTranspose2d(cin if i == 0 else width, width, 4, 2, 1, bias=False),
            nn.BatchNorm2d(width),
            nn.ReLU(inplace=True),
        ]
    layers.append(nn.Conv2d(width, points, 1))
    return nn.Sequential(*layers)
