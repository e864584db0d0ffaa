"""`detector=lightpointnet_skip`: LightPointNet with skips from the encoder into the decoder (not in the paper)."""

from __future__ import annotations

from pathlib import Path

from benchbench.nn.lightpointnet import LightPointNetSkip
from benchbench_plugins.detectors.lightpointnet import LightPointNetDetector


class LightPointNetSkipDetector(LightPointNetDetector):
    """Tab. 2's network plus 1×1 skips at 1/16, 1/8 and 1/4 resolution into the three deconv stages."""

    network_class = LightPointNetSkip
    shipped_weights = Path(__file__).resolve().parent / "weights" / "lightpointnet_skip.pt"
    train_estimate = "about 90 min (grown from the shipped LightPointNet)"

    def train_command(self) -> str:
        """Grown from the shipped LightPointNet weights, whose network it extends."""
        return (f"python -m benchbench.train detector={self.config.name} "
                f"init={LightPointNetDetector.shipped_weights}")
