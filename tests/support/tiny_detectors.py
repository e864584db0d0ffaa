"""Learned detectors for the backend, export and speed tests: a tiny network and LightPointNet, random weights.

The weights are random but seeded, with batch-norm statistics drawn too (so that folding them is
tested) and a sharpened last layer, so that the soft-argmax points move with the image instead
of sitting at the centre of a flat heatmap.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from benchbench.nn.checkpoints import CheckpointMeta, save_checkpoint
from benchbench.core.contracts import LearnedDetector, PluginConfig
from benchbench.nn.batched import predict_batched
from benchbench.nn.decode import IntegralDecoder
from benchbench.nn.detector import MEAN, STD, to_input
from benchbench.plots.scene_sketch import sketch_wheel_rail


class TinyPointNet(nn.Module):
    """256×256 → conv/2 → depthwise/2 → 1×1 → conv/2 → transposed conv ×2 → 1×1 → 64×64 heatmaps → points."""

    def __init__(self, width: int = 8) -> None:
        super().__init__()
        self.encoder = nn.Sequential(
            nn.Conv2d(3, width, 3, 2, 1, bias=False), nn.BatchNorm2d(width), nn.ReLU(),
            nn.Conv2d(width, width, 3, 2, 1, groups=width, bias=False), nn.BatchNorm2d(width), nn.ReLU(),
            nn.Conv2d(width, 2 * width, 1), nn.ReLU(),
            nn.Conv2d(2 * width, 2 * width, 3, 2, 1), nn.ReLU(),
        )
        self.head = nn.Sequential(
            nn.ConvTranspose2d(2 * width, 2 * width, 4, 2, 1, bias=False), nn.BatchNorm2d(2 * width), nn.ReLU(),
            nn.Conv2d(2 * width, 3, 1),
        )
        self.decode = IntegralDecoder()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decode(self.head(self.encoder(x)))


def randomise(network: nn.Module, seed: int, logit_std: float = 4.0) -> nn.Module:
    """Seeded random weights, batch-norm statistics of drawn RoIs (as a trained net has), logits of std `logit_std`."""
    generator = torch.Generator().manual_seed(seed)
    norms = [m for m in network.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    with torch.no_grad():
        for module in network.modules():
            if isinstance(module, nn.modules.conv._ConvNd):
                fan_in = module.weight[0].numel() if not module.transposed else module.weight.shape[0]
                module.weight.copy_(torch.randn(module.weight.shape, generator=generator) * (2.0 / fan_in) ** 0.5)
                if module.bias is not None:
                    module.bias.copy_(torch.randn(module.bias.shape, generator=generator) * 0.01)
        for norm in norms:
            norm.weight.copy_(torch.rand(norm.num_features, generator=generator) * 0.4 + 0.8)
            norm.bias.copy_(torch.randn(norm.num_features, generator=generator) * 0.1)
            norm.reset_running_stats()
            norm.momentum = None  # cumulative average over the pass below
        network.train()
        network(torch.from_numpy(to_input(sketches(8, seed))))
        network.eval()
        last = [m for m in network.modules() if isinstance(m, nn.Conv2d)][-1]
        logits: list[torch.Tensor] = []
        handle = last.register_forward_hook(lambda _m, _i, out: logits.append(out))
        network(torch.from_numpy(to_input(sketches(2, seed))))
        handle.remove()
        scale = logit_std / float(logits[0].std())
        last.weight.mul_(scale)
        if last.bias is not None:
            last.bias.mul_(scale)
    for norm in norms:
        norm.momentum = 0.1
    return network


class TinyDetector(LearnedDetector):
    """A LearnedDetector around TinyPointNet with seeded random weights."""

    @dataclass
    class Config(PluginConfig):
        seed: int = 0
        width: int = 8

    def __init__(self, config: "TinyDetector.Config") -> None:
        super().__init__(config)
        self.net = randomise(TinyPointNet(config.width), config.seed)

    def network(self) -> nn.Module:
        return self.net

    def preprocess(self, images: np.ndarray) -> np.ndarray:
        return to_input(images)

    def predict(self, images: np.ndarray) -> np.ndarray:
        return predict_batched(self.net, images, prepare=to_input)

    def normalisation(self) -> tuple[np.ndarray, np.ndarray]:
        return MEAN, STD


def tiny_detector(seed: int = 0) -> TinyDetector:
    """A tiny detector with seeded random weights."""
    return TinyDetector(TinyDetector.Config(name="tiny", seed=seed))


def lightpointnet_detector(folder: Path, seed: int = 0) -> LearnedDetector:
    """The lightpointnet plugin loading a checkpoint of seeded random weights written to `folder`."""
    from benchbench.core.config import build_plugin
    from benchbench.nn.lightpointnet import LightPointNet

    path = folder / f"lightpointnet-random-{seed}.pt"
    if not path.exists():
        meta = CheckpointMeta(plugin="lightpointnet", network_class="", input_shape=(3, 256, 256))
        save_checkpoint(path, randomise(LightPointNet(), seed), meta)
    return build_plugin("detector", {"name": "lightpointnet", "weights": str(path)})


def sketches(count: int, seed: int = 0) -> np.ndarray:
    """`count` drawn 256×256 wheel–rail RoIs (uint8 RGB), N×256×256×3."""
    return np.stack([sketch_wheel_rail(256, seed=seed + k)[0] for k in range(count)])
