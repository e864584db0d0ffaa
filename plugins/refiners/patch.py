"""`refiner=patch`: a small CNN that moves each point by what a full-resolution patch around it shows."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, ClassVar

import numpy as np
import torch

from benchbench.core.config import build_plugin
from benchbench.core.contracts import PluginConfig, Refiner, WeightsCard
from benchbench.core.hashing import canonical_json
from benchbench.core.keypoints import CROP_SIZE, POINT_NAMES
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, found, one_of
from benchbench.deploy.export import INPUT_NAME, export_onnx
from benchbench.deploy.quantize import CalibrationConfig, CalibrationData, QuantSettings, quantize_int8, spread
from benchbench.deploy.sessions import session_options
from benchbench.nn.checkpoints import checkpoint_meta, load_into, read_checkpoint
from benchbench.nn.complexity import count_complexity
from benchbench.nn.detector import MEAN, STD
from benchbench.nn.refiner import PatchRefinerNet, trained_refiner_dir
from benchbench.nn.weights import resolve_weights, weights_card


RUNTIMES: tuple[str, ...] = ("pytorch", "onnxruntime")
PRECISIONS: tuple[str, ...] = ("fp32", "int8")
INT8 = QuantSettings(ops=("Conv", "Gemm", "MatMul"))
"""The int8 refiner's quantisation: every convolution and the head's hidden layer (each over 1% of its work); the
output layer stays float, and the patch sampling is no layer of these."""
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
        """pytorch, or onnxruntime: the network exported to ONNX (for 256×256 crops) and run by ONNX Runtime."""
        precision: str = "fp32"
        """ONNX Runtime's model: fp32, or int8 (static quantisation calibrated on `calibration`, cached)."""
        calibration: CalibrationConfig = field(default_factory=CalibrationConfig)
        """The labelled training crops whose true points the int8 model is calibrated around."""
        threads: int = 1
        """ONNX Runtime intra-op threads (0: one per core). One by default: three small patches per crop gain less from a
        second thread than handing the work between cores costs, and the detector's session needs the cores between."""
        points: list[str] = field(default_factory=lambda: list(POINT_NAMES))
        """The points the refiner moves; the others keep the detector's place (and their patches cost nothing)."""

        def check(self) -> list[ConfigProblem]:
            """A known runtime and precision (int8 on onnxruntime only), at least one crop per pass, known points."""
            problems = [] if self.precision == "fp32" or self.runtime == "onnxruntime" else [
                ConfigProblem("precision", self.precision, "fp32 under runtime=pytorch (int8 runs on runtime=onnxruntime)")]
            if not self.points or not set(self.points) <= set(POINT_NAMES):
                problems.append(ConfigProblem("points", list(self.points), "a non-empty list of " + ", ".join(POINT_NAMES)))
            return [*super().check(), *problems, *found(one_of("runtime", self.runtime, RUNTIMES),
                                                         one_of("precision", self.precision, PRECISIONS),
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
        # only the points it moves are refined: the others' patches would cost a third of the work for nothing
        self.net.moved = tuple(k for k, name in enumerate(POINT_NAMES) if name in config.points)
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
        images = np.ascontiguousarray(images, dtype=np.uint8)
        out = [self.forward(images[start : start + size], centres[start : start + size])
               for start in range(0, len(points), size)]
        refined = np.concatenate(out) if out else np.zeros((0, 3, 2), np.float32)
        return np.where(missing, np.nan, refined).astype(np.float32)

    def torch_forward(self, images: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """Refined points of uint8 crops N×H×W×3 and centres N×3×2 on PyTorch."""
        with torch.inference_mode():
            # torch.from_numpy warns on a read-only array (a memory-mapped dataset's crops) and may not write to one
            return self.net(torch.from_numpy(np.require(images, requirements="W")), torch.from_numpy(centres)).numpy()

    def onnx_forward(self) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """torch_forward's counterpart on ONNX Runtime, the graph (the patches' sampling and normalisation
        included) exported once per weights."""
        import onnxruntime as ort

        model = export_onnx(self.net, (CROP_SIZE, CROP_SIZE), extra_inputs={POINTS_INPUT: torch.zeros(1, 3, 2)})
        if self.config.precision == "int8":
            model = quantize_int8(model, INT8, self.calibration())
        # its threads must not spin between calls: the detector's session runs on the same cores in between
        options = session_options(self.config.threads, "sequential", "all", spinning=False)
        session = ort.InferenceSession(str(model), options, providers=["CPUExecutionProvider"])
        return lambda x, centres: session.run(None, {INPUT_NAME: x, POINTS_INPUT: centres})[0]

    def calibration(self) -> CalibrationData:
        """Calibration inputs: uint8 crops of the configured dataset and their true points as the centres."""
        dataset = build_plugin("dataset", dict(self.config.calibration.dataset))
        count = self.config.calibration.images
        key = canonical_json({"dataset": asdict(dataset.config), "fingerprint": dataset.fingerprint(), "count": count,
                              "inputs": [INPUT_NAME, POINTS_INPUT]})

        def load() -> dict[str, np.ndarray]:
            samples = [s for s in spread(dataset, count) if s.keypoints is not None]
            if not samples or any(s.image.shape != (CROP_SIZE, CROP_SIZE, 3) for s in samples):
                raise ValueError(f"refiner int8 calibration needs labelled {CROP_SIZE}×{CROP_SIZE} crops; dataset "
                                 f"{dataset.config.name!r} has {'none' if not samples else samples[0].image.shape}")
            return {INPUT_NAME: np.stack([s.image for s in samples]).astype(np.uint8),
                    POINTS_INPUT: np.stack([s.keypoints for s in samples]).astype(np.float32)}

        return CalibrationData(key=key, load=load)

    def complexity(self) -> dict[str, float]:
        """params, and macs / flops for the patches of one crop, one per point it moves (the bilinear patch sampling
        not counted)."""
        patch, patches = self.net.patch, len(self.net.moved)
        # counted on one patch of each kind of point (per image: per patch)
        per_patch = count_complexity(self.net.offsets, (len(POINT_NAMES), self.net.channels, patch, patch))
        return {"params": per_patch["params"], "macs": patches * per_patch["macs"], "flops": patches * per_patch["flops"]}
