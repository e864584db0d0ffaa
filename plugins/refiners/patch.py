"""`refiner=patch`: a small CNN that moves each point by what a full-resolution patch around it shows."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, ClassVar

import numpy as np
import torch

from benchbench.core.contracts import PluginConfig, Refiner, WeightsCard
from benchbench.core.keypoints import CROP_SIZE
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, found, one_of
from benchbench.deploy.export import INPUT_NAME, export_onnx
from benchbench.nn.checkpoints import checkpoint_meta, load_into, read_checkpoint
from benchbench.nn.complexity import count_complexity
from benchbench.nn.detector import MEAN, STD, to_input
from benchbench.nn.refiner import PatchRefinerNet, trained_refiner_dir
from benchbench.nn.weights import resolve_weights, weights_card


RUNTIMES: tuple[str, ...] = ("pytorch", "onnxruntime")
POINTS_INPUT = "coarse_points"
"""Name of the exported graph's second input, the detector's points N×3×2."""


class PatchRefiner(Refiner):
    """PatchRefinerNet (benchbench.nn.refiner) on the detector's crops; its patch size comes with its weights."""

    @dataclass
    class Config(PluginConfig):
        weights: str = ""
        """Checkpoint to load; empty: the shipped weights, else the last `benchbench.train refiner=patch` result in the cache."""
        batch_size: int = 64
        """Crops per forward pass."""
        runtime: str = "pytorch"
        """pytorch, or onnxruntime: the network exported to ONNX (fp32, for 256×256 crops) and run by ONNX Runtime."""
        threads: int = 0
        """ONNX Runtime intra-op threads (0: one per core)."""

        def check(self) -> list[ConfigProblem]:
            """A known runtime, at least one crop per pass."""
            return [*super().check(), *found(one_of("runtime", self.runtime, RUNTIMES),
                                             at_least("batch_size", self.batch_size, 1, integer=True),
                                             at_least("threads", self.threads, 0, integer=True))]

    shipped_weights: ClassVar[Path] = Path(__file__).resolve().parent / "weights" / "patch.pt"

    def __init__(self, config: "PatchRefiner.Config") -> None:
        super().__init__(config)
        path = self.resolve_weights()
        self.net = PatchRefinerNet(**checkpoint_meta(read_checkpoint(path)).config)
        # the crops are normalised as the detectors' (to_input)
        self._card = weights_card(path, load_into(self.net, path, (3, self.net.patch, self.net.patch)), (MEAN, STD))
        self.net.eval()
        self.forward = self.onnx_forward() if config.runtime == "onnxruntime" else self.torch_forward

    def resolve_weights(self) -> Path:
        """The checkpoint to load: config.weights, shipped, or last trained."""
        name = self.config.name
        return resolve_weights(self.config.weights, (self.shipped_weights, trained_refiner_dir(name) / "best.pt"),
                               f"refiner {name!r} has no trained weights: train them with "
                               f"`python -m benchbench.train refiner={name}`, or pass refiner.weights=PATH")

    def weights_card(self) -> WeightsCard:
        """The card of the loaded weights: file, sha256, patch size, normalisation and training data."""
        return self._card

    def fingerprint(self) -> str:
        """sha256 of the weights file."""
        return self._card.fingerprint

    def refine(self, images: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The points moved by the network; a NaN point stays NaN (its patch is read at the origin, then dropped)."""
        points = np.asarray(points, dtype=np.float32)
        missing = np.isnan(points).any(axis=-1, keepdims=True)
        centres = np.where(missing, 0.0, points).astype(np.float32)
        size = self.config.batch_size
        out = [self.forward(to_input(images[start : start + size]), centres[start : start + size])
               for start in range(0, len(points), size)]
        refined = np.concatenate(out) if out else np.zeros((0, 3, 2), np.float32)
        return np.where(missing, np.nan, refined).astype(np.float32)

    def torch_forward(self, x: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """Refined points of normalised crops N×3×H×W and centres N×3×2 on PyTorch."""
        with torch.inference_mode():
            return self.net(torch.from_numpy(x), torch.from_numpy(centres)).numpy()

    def onnx_forward(self) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """torch_forward's counterpart on ONNX Runtime fp32, the graph exported once per weights."""
        import onnxruntime as ort

        model = export_onnx(self.net, (CROP_SIZE, CROP_SIZE), extra_inputs={POINTS_INPUT: torch.zeros(1, 3, 2)})
        options = ort.SessionOptions()
        options.intra_op_num_threads = self.config.threads
        session = ort.InferenceSession(str(model), options, providers=["CPUExecutionProvider"])
        return lambda x, centres: session.run(None, {INPUT_NAME: x, POINTS_INPUT: centres})[0]

    def complexity(self) -> dict[str, float]:
        """params, and macs / flops for the three patches of one crop (the bilinear patch sampling not counted)."""
        patch = self.net.patch
        per_patch = count_complexity(self.net.offsets, (3, 3, patch, patch))
        return {"params": per_patch["params"], "macs": 3 * per_patch["macs"], "flops": 3 * per_patch["flops"]}
