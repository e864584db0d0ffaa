"""`detector=poseresnet`: PoseResNet-50 SimpleBaseline, heatmap cross-entropy, argmax decoding with its quarter offset."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from benchbench.nn.detector import LearnedDetectorConfig, TorchPointDetector
from benchbench.nn.poseresnet import PoseResNet


class PoseResNetDetector(TorchPointDetector):
    """ResNet-50 trunk, three deconv blocks, argmax of the heatmaps moved a quarter cell towards the higher neighbour."""

    @dataclass
    class Config(LearnedDetectorConfig):
        deconv_width: int = 256
        """Channels of the three 4×4/2 transposed convs (SimpleBaseline: 256)."""

    network_class = PoseResNet
    objective = "heatmap"
    shipped_weights = Path(__file__).resolve().parent / "weights" / "poseresnet.pt"
    train_estimate = "about 1 h"
