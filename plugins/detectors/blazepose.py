"""`detector=blazepose`: BlazePose-style heatmap + regression network, two-stage training."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from benchbench.nn.blazepose import REGRESSION_WIDTH, BlazePose
from benchbench.nn.detector import LearnedDetectorConfig, TorchPointDetector


class BlazePoseDetector(TorchPointDetector):
    """Heatmap branch (PoseResNet-50) trained first, then frozen; the regression branch gives the points."""

    @dataclass
    class Config(LearnedDetectorConfig):
        deconv_width: int = 256
        """Channels of the heatmap branch's three 4×4/2 transposed convs."""
        reg_width: int = REGRESSION_WIDTH
        """Channels of the regression branch's two strided convs."""

    network_class = BlazePose
    objective = "blazepose"
    shipped_weights = Path(__file__).resolve().parent / "weights" / "blazepose.pt"
    train_estimate = "about 1.5 h"
