"""Static int8 quantisation of an exported network with ONNX Runtime, calibrated on training images.

The quantised model is cached beside the fp32 export, keyed by the fp32 file's hash, the
quantisation settings and the calibration data's fingerprint, so a sweep calibrates once.
"""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import cv2
import numpy as np

from benchbench.core.contracts import Dataset, LearnedDetector, Sample
from benchbench.core.hashing import KEY_CHARS, file_fingerprint, fingerprint_of
from benchbench.core.paths import atomic_path
from benchbench.deploy.export import INPUT_NAME, usable_onnx

FORMATS: tuple[str, ...] = ("qdq", "qoperator")
METHODS: tuple[str, ...] = ("minmax", "entropy", "percentile")
ACTIVATIONS: tuple[str, ...] = ("uint8", "int8")


@dataclass(frozen=True)
class QuantSettings:
    """How to quantise: format, granularity, which op types, calibration method, activation type."""

    format: str = "qdq"
    """qdq (QuantizeLinear/DequantizeLinear pairs, fused by ORT) or qoperator (QLinearConv etc.)."""
    per_channel: bool = True
    ops: tuple[str, ...] = ("Conv", "ConvTranspose", "Gemm", "MatMul")
    """Op types to quantise; the decode (softmax, weighted sums) always stays float."""
    method: str = "minmax"
    activation: str = "uint8"
    """uint8 (asymmetric, ORT CPU's u8s8 kernels) or int8 (TensorRT wants int8)."""
    symmetric: bool = False
    """Symmetric activation ranges (zero point 0), as TensorRT's explicit quantisation needs."""
    reduce_range: bool = True
    """7-bit weights. x86 CPUs without VNNI multiply u8 activations by s8 weights in pairs summed into a
    saturating 16-bit lane (255·127·2 > 32767), which moves LightPointNet's points by pixels there; with
    7-bit weights the pair sum fits, so an int8 model gives the same points on every x86 CPU."""
    float_output_layer: bool = True
    """Keep the last quantisable layer (the heatmap logits before the soft-argmax, or the regression
    output) in float: 8-bit logits move the soft-argmax by pixels, and the layer costs little."""
    min_macs_share: float = 0.01
    """Quantise only the layers with at least this share of the multiply-adds of all layers of `ops`
    (0: every one). The many small layers of an encoder like LightPointNet's (4% of its work, none
    over 0.5%) gain nothing from int8 once quantise/dequantise steps surround them, and bring most of
    the rounding: int8 of all layers moves its points 0.6 px from fp32 on average, of the 1%-layers
    (its decoder's phase convolutions, 94% of the work) 0.03 px, and runs faster."""

    def check(self) -> None:
        """Raise ValueError naming the bad field and the allowed values."""
        for name, value, allowed in (("format", self.format, FORMATS), ("method", self.method, METHODS),
                                     ("activation", self.activation, ACTIVATIONS)):
            if value not in allowed:
                raise ValueError(f"quantisation {name} {value!r} is not one of {', '.join(allowed)}")
        if not 0.0 <= self.min_macs_share < 1.0:
            raise ValueError(f"quantisation min_macs_share {self.min_macs_share!r} must lie in [0, 1)")


@dataclass
class CalibrationConfig:
    """Where the int8 calibration images come from: training images of a dataset."""

    dataset: dict[str, Any] = field(default_factory=lambda: {"name": "synthetic_stills", "split": "train"})
    """A dataset config node (name plus its options), built as dataset=<name> would be."""
    images: int = 64
    """How many images, spread evenly over the dataset."""


@dataclass
class CalibrationData:
    """Network inputs for calibration by graph input name (the same count of each, batch first), identified by
    `key` and loaded only when needed."""

    key: str
    load: Callable[[], dict[str, np.ndarray]] = field(repr=False)


def detector_input(detector: LearnedDetector, sample: Sample) -> np.ndarray:
    """One sample as the detector sees it: its RoI crop where known, resized to the input size, uint8."""
    image = sample.image
    width, height = detector.input_size
    box = sample.meta.roi_box
    if image.shape[:2] != (height, width) and box is not None:
        x, y, w, h = box
        image = image[y : y + h, x : x + w]
    if image.shape[:2] != (height, width):
        image = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)
    return image


def spread(dataset: Dataset, count: int) -> Iterator[Sample]:
    """`count` samples spread evenly over the dataset (all of them if it is smaller)."""
    step = max(1, len(dataset) // max(1, count))
    for index, sample in enumerate(dataset):
        if index % step == 0 and index // step < count:
            yield sample


def calibration_data(detector: LearnedDetector, dataset: Dataset, count: int,
                     preprocess: Callable[[np.ndarray], np.ndarray]) -> CalibrationData:
    """`count` images of a (training) dataset as the detector's uint8 crops through `preprocess` (what the
    network to calibrate takes: detector.preprocess, or the crops themselves), keyed by the data's fingerprint."""
    if len(dataset) == 0:
        raise ValueError(f"calibration dataset {dataset.config.name!r} has no samples")
    key = json.dumps({"dataset": asdict(dataset.config), "fingerprint": dataset.fingerprint(), "count": count,
                      "detector": type(detector).__name__, "input_size": list(detector.input_size)},
                     sort_keys=True, default=str)

    def load() -> dict[str, np.ndarray]:
        images = np.stack([detector_input(detector, s) for s in spread(dataset, count)])
        return {INPUT_NAME: np.ascontiguousarray(preprocess(images))}

    return CalibrationData(key=key, load=load)


class _Reader:
    """ONNX Runtime's CalibrationDataReader protocol over named arrays of inputs, one sample of each per call."""

    def __init__(self, inputs: dict[str, np.ndarray]) -> None:
        self.inputs = inputs
        self.count = min(len(values) for values in inputs.values())
        self.index = 0

    def get_next(self) -> dict[str, np.ndarray] | None:
        if self.index >= self.count:
            return None
        self.index += 1
        return {name: values[self.index - 1 : self.index] for name, values in self.inputs.items()}

    def rewind(self) -> None:
        self.index = 0


def output_layers(model: Path, ops: tuple[str, ...]) -> list[str]:
    """Names of the nodes of `ops` nearest the graph's outputs (reached from an output through other ops only),
    in graph order: the heatmap layer, or each phase's copy of it where the export folded it into the phases."""
    import onnx

    graph = onnx.load(str(model), load_external_data=False).graph
    producers = {name: node for node in graph.node for name in node.output}
    found: set[str] = set()
    seen: set[int] = set()
    pending = [output.name for output in graph.output]
    while pending:
        node = producers.get(pending.pop())
        if node is None or id(node) in seen:
            continue
        seen.add(id(node))
        if node.op_type in ops:
            found.add(node.name)
        else:
            pending.extend(node.input)
    return [node.name for node in graph.node if node.name in found]


def light_layers(model: Path, ops: tuple[str, ...], min_share: float) -> list[str]:
    """Names of the Conv/ConvTranspose nodes among `ops` with less than `min_share` of the multiply-adds of all
    such nodes, counted on the shapes of a shape-inferred model; nodes of unknown shape are not light."""
    import onnx

    graph = onnx.load(str(model), load_external_data=False).graph
    shapes = {info.name: [dim.dim_value or 1 for dim in info.type.tensor_type.shape.dim]
              for info in [*graph.value_info, *graph.input, *graph.output]}
    weights = {init.name: list(init.dims) for init in graph.initializer}
    weights.update({node.output[0]: list(node.attribute[0].t.dims) for node in graph.node
                    if node.op_type == "Constant" and node.attribute and node.attribute[0].name == "value"})
    macs: dict[str, int] = {}
    for node in graph.node:
        if node.op_type not in ops or node.op_type not in ("Conv", "ConvTranspose") or node.input[1] not in weights:
            continue
        # a Conv's work per output element, a ConvTranspose's per input element: (channels/groups)·k² each
        elements = shapes.get(node.output[0] if node.op_type == "Conv" else node.input[0])
        if elements is not None:
            macs[node.name] = int(np.prod(elements[1:]) * np.prod(weights[node.input[1]][1:]))
    total = sum(macs.values())
    return [name for name, count in macs.items() if count < min_share * total]


INT8_KEY = "benchbench.int8_key"
"""Metadata key of an int8 model holding int8_key() of the fp32 model, settings and calibration it was made from."""


def int8_key(model: Path, settings: QuantSettings, calibration: CalibrationData) -> str:
    """Hex sha256 of what makes an int8 model: the fp32 file, the quantisation settings and the calibration data."""
    return fingerprint_of({"model": file_fingerprint(model), "settings": asdict(settings), "calibration": calibration.key})


def quantized_path(model: Path, settings: QuantSettings, key: str) -> Path:
    """Where the int8 model of one fp32 model is cached, by its int8_key()."""
    return model.with_name(f"{model.stem}-int8-{settings.format}-{key[:KEY_CHARS]}.onnx")


def quantize_int8(model: Path, settings: QuantSettings, calibration: CalibrationData) -> Path:
    """The statically quantised int8 model of an fp32 ONNX model, calibrated once and cached."""
    import onnx

    settings.check()
    key = int8_key(model, settings, calibration)
    target = quantized_path(model, settings, key)
    # the name holds a prefix of the key only: a file planted under it, or left by other code, is made again
    if usable_onnx(target, key, INT8_KEY):
        return target
    from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    method = {"minmax": CalibrationMethod.MinMax, "entropy": CalibrationMethod.Entropy,
              "percentile": CalibrationMethod.Percentile}[settings.method]
    activation = QuantType.QUInt8 if settings.activation == "uint8" else QuantType.QInt8
    extra: dict[str, Any] = {"ActivationSymmetric": settings.symmetric, "WeightSymmetric": True}
    with atomic_path(target) as tmp, contextlib.ExitStack() as scratch:
        prepared = tmp.with_name(tmp.name + ".pre.onnx")
        scratch.callback(prepared.unlink, missing_ok=True)
        # pre-processing (shape inference, graph optimisation) is what ORT recommends before quantising;
        # it prints its progress, which is noise in a sweep
        with contextlib.redirect_stdout(io.StringIO()):
            quant_pre_process(str(model), str(prepared))
            quantize_static(
                str(prepared),
                str(tmp),
                _Reader(calibration.load()),
                quant_format=QuantFormat.QDQ if settings.format == "qdq" else QuantFormat.QOperator,
                op_types_to_quantize=list(settings.ops),
                per_channel=settings.per_channel,
                activation_type=activation,
                weight_type=QuantType.QInt8,
                calibrate_method=method,
                reduce_range=settings.reduce_range,
                nodes_to_exclude=[*(output_layers(prepared, settings.ops) if settings.float_output_layer else []),
                                  *light_layers(prepared, settings.ops, settings.min_macs_share)],
                extra_options=extra,
            )
        quantised = onnx.load(str(tmp))
        onnx.helper.set_model_props(quantised, {INT8_KEY: key})
        onnx.save(quantised, str(tmp))
    return target
