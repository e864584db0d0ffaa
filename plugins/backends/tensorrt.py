"""`backend=tensorrt`: the exported network through ONNX Runtime's TensorRT execution provider; fp16 or int8.

It runs where a CUDA device, the tensorrt package and an onnxruntime build with the TensorRT
provider (onnxruntime-gpu) exist; elsewhere prepare() raises BackendUnavailable naming what is
missing, so the run is recorded as unavailable and the sweep goes on. int8 uses explicit
quantisation: the same static quantisation as backend=onnxruntime, with symmetric int8
activations as TensorRT requires, so no TensorRT calibration table is needed.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from typing import Any

from benchbench.core.contracts import Backend, BackendUnavailable, LearnedDetector, PluginConfig, Predictor
from benchbench.core.paths import cache_dir
from benchbench.deploy.export import DEFAULT_OPSET, export_onnx
from benchbench.deploy.sessions import session_options
from benchbench_plugins.backends.onnxruntime import Int8Config, OrtPredictor, create_session, int8_model

PRECISIONS: tuple[str, ...] = ("fp16", "int8")
PROVIDER = "TensorrtExecutionProvider"


def missing_requirements() -> list[str]:
    """What this machine lacks for TensorRT, one reason each (empty where it has everything)."""
    reasons: list[str] = []
    if importlib.util.find_spec("tensorrt") is None:
        reasons.append("the 'tensorrt' Python package is not installed")
    try:
        import onnxruntime as ort

        providers = ort.get_available_providers()
        if PROVIDER not in providers:
            reasons.append(f"onnxruntime {ort.__version__} has no {PROVIDER} (providers: {', '.join(providers)}; "
                           "install onnxruntime-gpu)")
    except ImportError:
        reasons.append("the onnxruntime package is not installed")
    if not cuda_device_present():
        reasons.append("no CUDA device is visible")
    return reasons


def cuda_device_present() -> bool:
    """True where torch sees a CUDA device."""
    import torch

    return bool(torch.cuda.is_available() and torch.cuda.device_count() > 0)


class TensorRTBackend(Backend):
    """TensorRT (via ONNX Runtime's TensorRT execution provider) on a CUDA device: fp16 or int8."""

    @dataclass
    class Config(PluginConfig):
        precision: str = "fp16"
        """fp16 or int8 (int8 with fp16 fallback for layers that stay unquantised)."""
        device: int = 0
        """CUDA device index."""
        workspace_mb: int = 2048
        """Workspace TensorRT may use while building engines."""
        opset: int = DEFAULT_OPSET
        int8: Int8Config = field(default_factory=Int8Config)

    def prepare(self, detector: LearnedDetector) -> Predictor:
        """A TensorRT session of the detector's exported network; BackendUnavailable where it cannot run here."""
        config = self.config
        if config.precision not in PRECISIONS:
            raise ValueError(f"tensorrt precision {config.precision!r} is not one of {', '.join(PRECISIONS)}")
        reasons = missing_requirements()
        if reasons:
            raise BackendUnavailable("tensorrt needs a CUDA device, the tensorrt package and onnxruntime-gpu: "
                                     + "; ".join(reasons))
        model = export_onnx(detector.network(), tuple(detector.input_size), config.opset)
        if config.precision == "int8":
            model = int8_model(detector, model, config.int8, activation="int8", symmetric=True,
                               preprocess=detector.preprocess)
        engines = cache_dir() / "tensorrt"
        engines.mkdir(parents=True, exist_ok=True)
        provider_options: dict[str, Any] = {
            "device_id": config.device,
            "trt_fp16_enable": True,
            "trt_int8_enable": config.precision == "int8",
            "trt_max_workspace_size": config.workspace_mb * 1024 * 1024,
            "trt_engine_cache_enable": True,
            "trt_engine_cache_path": str(engines),
        }
        session = create_session(model, session_options(1, "sequential", "basic", True),
                                 [(PROVIDER, provider_options), ("CUDAExecutionProvider", {"device_id": config.device})])
        # ONNX Runtime silently falls back to other providers when TensorRT fails to load
        if session.get_providers()[0] != PROVIDER:
            raise BackendUnavailable(f"onnxruntime could not start {PROVIDER} (session providers: "
                                     f"{', '.join(session.get_providers())}); check the TensorRT libraries")
        return OrtPredictor(session, threads=1, model=model)
