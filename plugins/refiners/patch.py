"""`refiner=patch`: a small CNN that moves each point by what a full-resolution patch around it shows."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import torch

from benchbench.core.contracts import MissingWeights, PluginConfig, Refiner
from benchbench.core.paths import file_sha256
from benchbench.nn.checkpoints import checkpoint_meta, load_into, read_checkpoint
from benchbench.nn.complexity import count_complexity
from benchbench.nn.detector import to_input
from benchbench.nn.refiner import PatchRefinerNet, trained_refiner_dir


class PatchRefiner(Refiner):
    """PatchRefinerNet (benchbench.nn.refiner) on the detector's crops; its patch size comes with its weights."""

    @dataclass
    class Config(PluginConfig):
        weights: str = ""
        """Checkpoint to load; empty: the shipped weights, else the last `benchbench.train refiner=patch` result in the cache."""
        batch_size: int = 64
        """Crops per forward pass."""

    shipped_weights: ClassVar[Path] = Path(__file__).resolve().parent / "weights" / "patch.pt"

    def __init__(self, config: "PatchRefiner.Config") -> None:
        super().__init__(config)
        self.weights_path = self.resolve_weights()
        meta = checkpoint_meta(read_checkpoint(self.weights_path))
        self.net = PatchRefinerNet(**meta.config)
        load_into(self.net, self.weights_path, (3, self.net.patch, self.net.patch))
        self.net.eval()

    def resolve_weights(self) -> Path:
        """The checkpoint to load: config.weights, shipped, or last trained."""
        if self.config.weights:
            return Path(self.config.weights).expanduser()
        for candidate in (self.shipped_weights, trained_refiner_dir(self.config.name) / "best.pt"):
            if candidate.is_file():
                return candidate
        raise MissingWeights(f"refiner {self.config.name!r} has no trained weights: train them with "
                             f"`python -m benchbench.train refiner={self.config.name}`, or pass refiner.weights=PATH")

    def fingerprint(self) -> str:
        """sha256 of the weights file."""
        return file_sha256(self.weights_path)

    def refine(self, images: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The points moved by the network; a NaN point stays NaN (its patch is read at the origin, then dropped)."""
        points = np.asarray(points, dtype=np.float32)
        missing = np.isnan(points).any(axis=-1, keepdims=True)
        centres = np.where(missing, 0.0, points).astype(np.float32)
        out = []
        with torch.inference_mode():
            for start in range(0, len(points), self.config.batch_size):
                end = start + self.config.batch_size
                x = torch.from_numpy(to_input(images[start:end]))
                out.append(self.net(x, torch.from_numpy(centres[start:end])).numpy())
        refined = np.concatenate(out) if out else np.zeros((0, 3, 2), np.float32)
        return np.where(missing, np.nan, refined).astype(np.float32)

    def complexity(self) -> dict[str, float]:
        """params, and macs / flops for the three patches of one crop (the bilinear patch sampling not counted)."""
        patch = self.net.patch
        per_patch = count_complexity(self.net.offsets, (3, 3, patch, patch))
        return {"params": per_patch["params"], "macs": 3 * per_patch["macs"], "flops": 3 * per_patch["flops"]}
