"""The one LearnedDetector behind every CNN plugin: weights resolution, preprocessing, predict.

A plugin (plugins/detectors/<name>.py) only names its network class, its options and its
training objective; everything else is here.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar, Sequence

import cv2
import numpy as np
import torch
from torch import nn

from benchbench.core.config import MAX_BATCH
from benchbench.core.contracts import LearnedDetector, PluginConfig, WeightsCard
from benchbench.core.paths import cache_dir
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import between, found
from benchbench.nn.batched import predict_batched
from benchbench.nn.checkpoints import load_into
from benchbench.nn.weights import resolve_weights, weights_card

MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)
"""Per-channel input normalisation (ImageNet statistics); part of what the weights were trained on."""


def trained_dir(detector: str) -> Path:
    """Where `python -m benchbench.train detector=<name>` writes its checkpoints by default."""
    return cache_dir() / "train" / detector


def uint8_normalisation(mean: Sequence[float], std: Sequence[float]) -> tuple[torch.Tensor, torch.Tensor]:
    """float32 per-channel (offset, scale) such that (x − offset) · scale = (x / 255 − mean) / std for uint8 values x."""
    return (torch.tensor(np.asarray(mean, np.float32) * 255.0),
            torch.tensor(1.0 / (np.asarray(std, np.float32) * 255.0)))


def to_input(images: np.ndarray) -> np.ndarray:
    """uint8 N×H×W×3 RGB -> float32 N×3×H×W, scaled to [0, 1] and normalised per channel."""
    scaled = (np.asarray(images, dtype=np.float32) / 255.0 - MEAN) / STD
    return np.ascontiguousarray(scaled.transpose(0, 3, 1, 2))


DEVICE = re.compile(r"cpu|mps|(cuda|xpu)(:\d+)?")
"""The torch devices a detector can run on."""


@dataclass
class LearnedDetectorConfig(PluginConfig):
    """Options shared by every CNN detector."""

    weights: str = ""
    """Checkpoint to load; empty: the shipped weights, else the last `benchbench.train` result in the cache."""
    auto_train: bool = False
    """Train (profile=full) when no weights are found, instead of failing."""
    device: str = "cpu"
    channels_last: bool = True
    """NHWC memory layout of predict() (faster convolutions on CPU); a run's backend sets its own."""
    batch_size: int = 16
    """Images per forward pass in predict(); a run passes the detector its own `batch_size` images at a time."""

    def check(self) -> list[ConfigProblem]:
        """A batch of 1..MAX_BATCH images, a device torch can name."""
        device = None if isinstance(self.device, str) and DEVICE.fullmatch(self.device) else ConfigProblem(
            "device", self.device, "cpu, cuda, cuda:N, mps or xpu[:N]")
        return [*super().check(), *found(between("batch_size", self.batch_size, 1, MAX_BATCH, integer=True), device)]


class TorchPointDetector(LearnedDetector):
    """A CNN whose forward returns (N, 3, 2) points; subclasses set `network_class` and `objective`."""

    Config: ClassVar[type[PluginConfig]] = LearnedDetectorConfig
    network_class: ClassVar[type[nn.Module]]
    objective: ClassVar[str] = "integral"
    """How it is trained: a key of benchbench.training.objectives.OBJECTIVES (integral, heatmap, blazepose)."""
    train_estimate: ClassVar[str] = ""
    """About how long `profile=full` training takes on a 2-core CPU."""
    shipped_weights: ClassVar[Path | None] = None
    """The weights file the plugin ships next to its module, where it ships one."""

    def __init__(self, config: LearnedDetectorConfig) -> None:
        super().__init__(config)
        path = self.resolve_weights()
        self._net = self.build_network(config)
        self._card = weights_card(path, load_into(self._net, path, (3, *self.input_size[::-1])), self.normalisation())
        self._net.eval().to(config.device)
        if config.channels_last:
            self._net.to(memory_format=torch.channels_last)

    @classmethod
    def network_options(cls, config: LearnedDetectorConfig) -> dict[str, Any]:
        """Keyword arguments of the network class: the config fields beyond the shared ones."""
        shared = set(LearnedDetectorConfig.__dataclass_fields__)
        return {k: v for k, v in asdict(config).items() if k not in shared}

    @classmethod
    def build_network(cls, config: LearnedDetectorConfig) -> nn.Module:
        """A freshly initialised network with this config's options."""
        return cls.network_class(**cls.network_options(config))

    def train_command(self) -> str:
        """The command that trains this detector's default weights."""
        return f"python -m benchbench.train detector={self.config.name}"

    def resolve_weights(self) -> Path:
        """The checkpoint to load: config.weights, shipped, last trained, or trained now (auto_train)."""
        name = self.config.name
        return resolve_weights(self.config.weights, (self.shipped_weights, trained_dir(name) / "best.pt"), (
            f"detector {name!r} has no trained weights: train them with `{self.train_command()}` "
            f"({self.train_estimate} on a 2-core Xeon CPU), or pass detector.weights=PATH, "
            f"or set detector.auto_train=true"
        ))

    def weights_card(self) -> WeightsCard:
        """The card of the loaded weights: file, sha256, input, normalisation and training data."""
        return self._card

    def fingerprint(self) -> str:
        """sha256 of the weights file."""
        return self._card.fingerprint

    def network(self) -> nn.Module:
        return self._net

    def preprocess(self, images: np.ndarray) -> np.ndarray:
        """uint8 N×H×W×3 RGB at the input size -> float32 N×3×H×W, normalised."""
        images = np.asarray(images)
        if images.ndim != 4 or images.shape[1:3] != tuple(self.input_size[::-1]) or images.shape[3] != 3:
            raise ValueError(f"{self.config.name} takes N×{self.input_size[1]}×{self.input_size[0]}×3 images, got {images.shape}")
        return to_input(images)

    def normalisation(self) -> tuple[np.ndarray, np.ndarray]:
        """MEAN and STD: preprocess is to_input."""
        return MEAN, STD

    def predict(self, images: np.ndarray) -> np.ndarray:
        """N×H×W×3 uint8 images (any size; resized to the input) -> N×3×2 points in their pixels."""
        images = np.asarray(images)
        height, width = images.shape[1:3]
        target = tuple(self.input_size)
        if (width, height) != target:
            images = np.stack([cv2.resize(im, target, interpolation=cv2.INTER_AREA) for im in images])
        layout = torch.channels_last if self.config.channels_last else torch.contiguous_format
        points = predict_batched(self._net, images, self.config.batch_size, prepare=self.preprocess,
                                 device=self.config.device, memory_format=layout)
        if (width, height) != target:
            # Pixel centres: x_in + 0.5 scales with the image, not x_in.
            scale = np.array([width / target[0], height / target[1]], dtype=np.float32)
            points = (points + 0.5) * scale - 0.5
        return points

