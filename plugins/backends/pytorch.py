"""`backend=pytorch`: the detector's torch module in eager mode; fp32 or bf16 autocast, optionally channels_last.

The runner's image path (prepare_images) runs the module behind an ImageInput, which takes the uint8
crops and normalises them in torch.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from functools import partial

import numpy as np
import torch

from benchbench.core.contracts import Backend, BackendUnavailable, ImagePredictor, LearnedDetector, PluginConfig, Predictor
from benchbench.deploy.image_input import ImageInput, image_batch
from benchbench.nn.batched import predict_batched
from benchbench.nn.cpu import bf16_supported

PRECISIONS: tuple[str, ...] = ("fp32", "bf16")


class TorchPredictor:
    """float32 N×3×H×W (or uint8 N×H×W×3 crops for an ImageInput module) -> float32 N×3×2 points through a torch
    module, in inference mode."""

    def __init__(self, network: torch.nn.Module, bf16: bool, memory_format: torch.memory_format) -> None:
        self.network = network
        self.bf16 = bf16
        self.memory_format = memory_format
        self.threads = torch.get_num_threads()

    def __call__(self, inputs: np.ndarray) -> np.ndarray:
        """Points of one batch of inputs."""
        # autocast leaves softmax and the weighted sums of the decode in fp32 (the decoders cast to float)
        return predict_batched(self.network, inputs, memory_format=self.memory_format, bf16=self.bf16)


class PyTorchBackend(Backend):
    """PyTorch eager on the CPU: fp32, or bf16 autocast where the CPU has bf16 (AMX / avx512_bf16)."""

    @dataclass
    class Config(PluginConfig):
        precision: str = "fp32"
        """fp32 or bf16 (autocast: convolutions in bf16, the decode in fp32)."""
        channels_last: bool = False
        """NHWC memory format, which oneDNN's convolution kernels prefer (False: plain eager, as the paper)."""
        threads: int = 0
        """torch.set_num_threads for the whole process; 0: leave torch's default (one per core)."""

    def prepare(self, detector: LearnedDetector) -> Predictor:
        """A predictor on a copy of the detector's network (the memory format is changed in place)."""
        return TorchPredictor(self.network(detector), self.config.precision == "bf16", self.memory_format)

    def prepare_images(self, detector: LearnedDetector) -> ImagePredictor:
        """A predictor taking the uint8 crops, normalised in torch before the network (where the detector says how)."""
        normalisation = detector.normalisation()
        if normalisation is None:
            return super().prepare_images(detector)
        network = ImageInput(self.network(detector), *normalisation, memory_format=self.memory_format)
        predictor = TorchPredictor(network, self.config.precision == "bf16", self.memory_format)
        return ImagePredictor(partial(image_batch, size=tuple(detector.input_size)), predictor, predictor.threads)

    @property
    def memory_format(self) -> torch.memory_format:
        """The layout of the network and its input: the backend's choice, whatever the detector's own module uses."""
        return torch.channels_last if self.config.channels_last else torch.contiguous_format

    def network(self, detector: LearnedDetector) -> torch.nn.Module:
        """An eval copy of the detector's network in this backend's memory format; checks precision and sets threads."""
        config = self.config
        if config.precision not in PRECISIONS:
            raise ValueError(f"pytorch precision {config.precision!r} is not one of {', '.join(PRECISIONS)}")
        if config.precision == "bf16" and not bf16_supported():
            raise BackendUnavailable("pytorch bf16: this CPU has no bf16 support in oneDNN (needs avx512_bf16 or AMX)")
        if config.threads > 0:
            torch.set_num_threads(config.threads)
        return copy.deepcopy(detector.network()).eval().to(memory_format=self.memory_format)
