"""`detector=receptionnet`: ReceptionNet (Inception-v4 stem, reception block), integral regression."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from benchbench.nn.detector import LearnedDetectorConfig, TorchPointDetector
from benchbench.nn.receptionnet import DECONV_WIDTH, ReceptionNet


class ReceptionNetDetector(TorchPointDetector):
    """Inception-v4 stem, one reception block, 4×4/4 transposed conv, soft-argmax to points."""

    @dataclass
    class Config(LearnedDetectorConfig):
        width: int = 512
        """Channels of the reception block at 16×16."""
        deconv_width: int = DECONV_WIDTH
        """Channels of the 4×4/4 transposed conv."""

    network_class = ReceptionNet
    objective = "integral"
    shipped_weights = Path(__file__).resolve().parent / "weights" / "receptionnet.pt"
    train_estimate = "about 25 min"
