"""`detector=lightpointnet_clean`: the paper's LightPointNet trained without corruptions (Fig. 13 a)."""

from __future__ import annotations

from pathlib import Path

from benchbench.data.augment import geometric_entries
from benchbench_plugins.detectors.lightpointnet import LightPointNetDetector


class LightPointNetCleanDetector(LightPointNetDetector):
    """Tab. 2's network trained with the paper's geometric augmentation only: crops, flips, rotation, perspective."""

    shipped_weights = Path(__file__).resolve().parent / "weights" / "lightpointnet_clean.pt"
    train_estimate = "about 60 min"

    def train_command(self) -> str:
        """From scratch, with the geometric steps of the paper's augmentation and none of its corruptions."""
        entries = ",".join(entry.override() for entry in geometric_entries())
        return f"python -m benchbench.train detector={self.config.name} 'augment.entries=[{entries}]'"
