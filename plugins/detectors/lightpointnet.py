"""`detector=lightpointnet`: the paper's LightPointNet (Tab. 2), integral regression."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from benchbench.nn.detector import LearnedDetectorConfig, TorchPointDetector
from benchbench.nn.lightpointnet import LightPointNet


class LightPointNetDetector(TorchPointDetector):
    """MobileNetV3-style encoder, three deconv blocks, soft-argmax to points."""

    @dataclass
    class Config(LearnedDetectorConfig):
        deconv_width: int = 256
        """Channels of the three 4×4/2 transposed convs (Tab. 2: 256)."""

    network_class = LightPointNet
    objective = "integral"
    shipped_weights = Path(__file__).resolve().parent / "weights" / "lightpointnet.pt"
    train_estimate = "about 20 min"
