"""`backend=onnxruntime`: the exported network (decode included) in an ONNX Runtime CPU session; fp32 or int8.

The runner's image path (prepare_images) exports the network behind an ImageInput, so that the
session takes the uint8 crops and normalises them in the graph.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import torch
from torch import nn

from benchbench.core.config import build_plugin
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, between, found, one_of
from benchbench.core.contracts import (Backend, BackendUnavailable, Dataset, ImagePredictor, LearnedDetector, PluginConfig,
                                       Predictor)
from benchbench.deploy.deconv import rewrite_transposed_convs
from benchbench.deploy.export import DEFAULT_OPSET, INPUT_NAME, export_onnx
from benchbench.deploy.image_input import ImageInput, image_batch
from benchbench.deploy.quantize import CalibrationConfig, CalibrationData, QuantSettings, calibration_data, quantize_int8
from benchbench.deploy.sessions import EXECUTION_MODES, OPTIMISATION_LEVELS, session_options

PRECISIONS: tuple[str, ...] = ("fp32", "int8")


@dataclass
class Int8Config:
    """Static int8 quantisation (onnxruntime.quantization)."""

    format: str = "qdq"
    """qdq or qoperator."""
    per_channel: bool = True
    ops: list[str] = field(default_factory=lambda: ["Conv", "ConvTranspose", "Gemm", "MatMul"])
    """Op types to quantise (drop ConvTranspose to keep the decoder in fp32)."""
    method: str = "minmax"
    """Calibration method: minmax, entropy or percentile."""
    float_output_layer: bool = True
    """Keep the layer that produces the heatmaps (or coordinates) in float."""
    min_macs_share: float = 0.01
    """Quantise only the layers with at least this share of the network's multiply-adds (0: all of `ops`):
    LightPointNet's decoder in int8, its small encoder layers in float, for points within 0.03 px of fp32."""
    reduce_range: bool = True
    """7-bit weights: the same points on every x86 CPU (8-bit weights saturate on CPUs without VNNI)."""
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)


class OrtPredictor:
    """The graph's input (float32 N×3×H×W, or uint8 N×H×W×3 crops for an ImageInput export) -> float32 N×3×2 points
    through ONNX Runtime sessions: one, or several side by side that share a batch between them."""

    def __init__(self, sessions: Sequence[Any], threads: int, model: Path) -> None:
        self.sessions = list(sessions)
        self.session = self.sessions[0]
        self.threads = threads
        self.model = model
        self.providers = tuple(self.session.get_providers())
        self.dtype = np.uint8 if self.session.get_inputs()[0].type == "tensor(uint8)" else np.float32
        # ONNX Runtime releases the GIL while it runs, so threads here run the sessions in parallel
        self._pool = ThreadPoolExecutor(len(self.sessions)) if len(self.sessions) > 1 else None

    def __call__(self, inputs: np.ndarray) -> np.ndarray:
        batch = np.ascontiguousarray(inputs, dtype=self.dtype)
        if self._pool is None or len(batch) < 2:
            return self.session.run(None, {INPUT_NAME: batch})[0]
        parts = np.array_split(batch, min(len(self.sessions), len(batch)))
        runs = self._pool.map(lambda job: job[0].run(None, {INPUT_NAME: job[1]})[0], zip(self.sessions, parts))
        return np.concatenate(list(runs))


def resolved_threads(threads: int) -> int:
    """The intra-op thread count a session gets: `threads`, or one per core where 0."""
    return threads if threads > 0 else (os.cpu_count() or 1)


def create_session(model: Path, options: Any, providers: Sequence[Any]) -> Any:
    """An InferenceSession on the given providers; BackendUnavailable where onnxruntime is missing."""
    try:
        import onnxruntime as ort
    except ImportError as exc:
        raise BackendUnavailable(f"the onnxruntime package is not installed ({exc})") from exc
    return ort.InferenceSession(str(model), options, providers=list(providers))


def int8_model(detector: LearnedDetector, model: Path, int8: Int8Config, activation: str, symmetric: bool,
               preprocess: Callable[[np.ndarray], np.ndarray]) -> Path:
    """The int8 version of an exported model, calibrated on the configured training images through `preprocess`
    (the crops to what the model takes)."""
    settings = QuantSettings(format=int8.format, per_channel=int8.per_channel, ops=tuple(int8.ops),
                             method=int8.method, activation=activation, symmetric=symmetric,
                             float_output_layer=int8.float_output_layer, min_macs_share=int8.min_macs_share,
                             reduce_range=int8.reduce_range)
    return quantize_int8(model, settings, calibration_for(detector, int8.calibration, preprocess))


def calibration_for(detector: LearnedDetector, config: CalibrationConfig,
                    preprocess: Callable[[np.ndarray], np.ndarray]) -> CalibrationData:
    """Calibration inputs from the configured dataset (built like a run's dataset)."""
    dataset = build_plugin("dataset", dict(config.dataset))
    assert isinstance(dataset, Dataset)
    return calibration_data(detector, dataset, config.images, preprocess)


class OnnxRuntimeBackend(Backend):
    """ONNX Runtime on the CPU: fp32, or int8 by static quantisation calibrated on training images."""

    @dataclass
    class Config(PluginConfig):
        precision: str = "fp32"
        """fp32 or int8."""
        threads: int = 0
        """Intra-op threads; 0: one per core."""
        execution_mode: str = "sequential"
        """sequential or parallel (inter-op parallelism; these networks are chains, so sequential)."""
        graph_optimization: str = "all"
        """disable, basic, extended or all (all adds the NCHWc layout transforms of the CPU provider)."""
        spinning: bool = True
        """Let idle worker threads spin for the next call (lower latency, busier cores)."""
        instances: int = 1
        """Sessions side by side, each on threads/instances intra-op threads, that split a batch between them:
        more images per second at batch 16 where one session's threads scale short of their number (2 on
        two cores: about 1.15× a session of 2 threads), at the cost of a single image's latency, which then
        runs on one instance's threads."""
        deconv_as_conv: bool = True
        """Export transposed convs as phase convs + depth-to-space (benchbench.deploy.deconv), batch norm, ReLU and
        a following 1×1 heatmap layer folded in: the same function and true MACs, faster in fp32, and int8 then
        covers the decoder (the CPU provider has no int8 transposed conv). False exports the network as it is."""
        opset: int = DEFAULT_OPSET
        int8: Int8Config = field(default_factory=Int8Config)

        def check(self) -> list[ConfigProblem]:
            """Threads of 0 (one per core) or more, at least one instance, a known precision, mode and level."""
            return [*super().check(), *found(at_least("threads", self.threads, 0, integer=True),
                                             at_least("instances", self.instances, 1, integer=True),
                                             one_of("precision", self.precision, PRECISIONS),
                                             one_of("execution_mode", self.execution_mode, EXECUTION_MODES),
                                             one_of("graph_optimization", self.graph_optimization, OPTIMISATION_LEVELS),
                                             between("opset", self.opset, 7, 21, integer=True))]

    def prepare(self, detector: LearnedDetector) -> Predictor:
        """An ONNX Runtime CPU session of the detector's exported (and for int8, quantised) network."""
        return self.session(detector, self.network(detector), detector.preprocess)

    def prepare_images(self, detector: LearnedDetector) -> ImagePredictor:
        """A session taking the uint8 crops, the detector's normalisation the graph's first ops (where it has one)."""
        normalisation = detector.normalisation()
        if normalisation is None:
            return super().prepare_images(detector)
        crops = partial(image_batch, size=tuple(detector.input_size))
        predictor = self.session(detector, ImageInput(self.network(detector), *normalisation), crops)
        return ImagePredictor(crops, predictor, predictor.threads)

    def network(self, detector: LearnedDetector) -> nn.Module:
        """The detector's network as this backend exports it: transposed convs rewritten where deconv_as_conv."""
        network = detector.network()
        if not self.config.deconv_as_conv:
            return network
        width, height = detector.input_size
        return rewrite_transposed_convs(network, torch.zeros(1, 3, height, width))

    def session(self, detector: LearnedDetector, network: nn.Module,
                preprocess: Callable[[np.ndarray], np.ndarray]) -> OrtPredictor:
        """A session of `network` exported, and for int8 quantised on calibration crops through `preprocess`."""
        config = self.config
        model = export_onnx(network, tuple(detector.input_size), config.opset)
        if config.precision == "int8":
            model = int8_model(detector, model, config.int8, activation="uint8", symmetric=False, preprocess=preprocess)
        threads = resolved_threads(config.threads)
        each = max(1, threads // config.instances)
        options = session_options(each, config.execution_mode, config.graph_optimization, config.spinning)
        sessions = [create_session(model, options, ["CPUExecutionProvider"]) for _ in range(config.instances)]
        return OrtPredictor(sessions, each * config.instances, model)
