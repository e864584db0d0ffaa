"""`backend=pytorch`: the detector's torch module in eager mode; fp32 or bf16 autocast, optionally channels_last."""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch

from benchbench.core.contracts import Backend, BackendUnavailable, LearnedDetector, PluginConfig, Predictor

PRECISIONS: tuple[str, ...] = ("fp32", "bf16")


def bf16_supported() -> bool:
    """True where oneDNN has bf16 kernels for this CPU (avx512_bf16 or AMX)."""
    return bool(torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported())


class TorchPredictor:
    """float32 N×3×H×W -> float32 N×3×2 points through a torch module, in inference mode."""

    def __init__(self, network: torch.nn.Module, bf16: bool, channels_last: bool) -> None:
        self.network = network
        self.bf16 = bf16
        self.memory_format = torch.channels_last if channels_last else torch.contiguous_format
        self.threads = torch.get_num_threads()

    def __call__(self, inputs: np.ndarray) -> np.ndarray:
        batch = torch.from_numpy(np.ascontiguousarray(inputs, dtype=np.float32)).contiguous(memory_format=self.memory_format)
        # autocast leaves softmax and the weighted sums of the decode in fp32 (the decoders cast to float)
        with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bf16):
            points = self.network(batch)
        return points.float().numpy()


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
        config = self.config
        if config.precision not in PRECISIONS:
            raise ValueError(f"pytorch precision {config.precision!r} is not one of {', '.join(PRECISIONS)}")
        if config.precision == "bf16" and not bf16_supported():
            raise BackendUnavailable("pytorch bf16: this CPU has no bf16 support in oneDNN (needs avx512_bf16 or AMX)")
        if config.threads > 0:
            torch.set_num_threads(config.threads)
        # the memory format is this backend's choice, whatever the detector's own module uses
        layout = torch.channels_last if config.channels_last else torch.contiguous_format
        network = copy.deepcopy(detector.network()).eval().to(memory_format=layout)
        return TorchPredictor(network, config.precision == "bf16", config.channels_last)
