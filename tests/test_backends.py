"""Backends (pytorch, onnxruntime fp32/int8, tensorrt) on real sessions, and the cached ONNX export."""

from __future__ import annotations

import copy
import importlib.util
import time
from pathlib import Path

import numpy as np
import onnx
import pytest
import torch

from benchbench.core.config import build_plugin
from benchbench.nn.complexity import count_complexity
from benchbench.nn.cpu import bf16_supported
from benchbench.nn.detector import to_input
from benchbench.nn.lightpointnet import LightPointNetSkip
from benchbench.core.contracts import Backend, BackendUnavailable
from benchbench.core.problems import ConfigError
from benchbench.deploy.deconv import SubPixelConvTranspose, convertible, rewrite_transposed_convs
from benchbench.deploy.export import INPUT_NAME, OUTPUT_NAME, export_onnx, network_hash
from benchbench.deploy.image_input import ImageInput
from benchbench.core.registry import get_plugin_class
from benchbench.run.speed import measure_speed
from benchbench_plugins.backends.tensorrt import missing_requirements
from support.tiny_detectors import lightpointnet_detector, sketches, tiny_detector

SHIPPED_LIGHTPOINTNET = get_plugin_class("detector", "lightpointnet").shipped_weights


@pytest.fixture(autouse=True)
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Every test exports into its own cache folder."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("BENCHBENCH_CACHE", str(folder))
    return folder


def backend(name: str, **options: object) -> Backend:
    """A backend plugin built from its config node, as a run builds it."""
    built = build_plugin("backend", {"name": name, **options})
    assert isinstance(built, Backend)
    return built


def test_backends_are_registered_plugins() -> None:
    for name in ("pytorch", "onnxruntime", "tensorrt"):
        assert issubclass(get_plugin_class("backend", name), Backend)
    int8 = backend("onnxruntime", precision="int8", int8={"format": "qoperator", "ops": ["Conv"]})
    assert int8.config.int8.format == "qoperator" and int8.config.int8.ops == ["Conv"]
    assert int8.config.int8.calibration.images == 64


ORT_VARIANTS: tuple[dict[str, object], ...] = (
    {"deconv_as_conv": False, "graph_optimization": "disable"},
    {"deconv_as_conv": False, "graph_optimization": "basic"},
    {"deconv_as_conv": False, "graph_optimization": "all"},
    {"deconv_as_conv": True, "graph_optimization": "basic"},
    {"deconv_as_conv": True, "graph_optimization": "all"},
)


def test_onnxruntime_fp32_agrees_with_pytorch_on_the_tiny_net() -> None:
    detector = tiny_detector(seed=1)
    inputs = detector.preprocess(sketches(5, seed=3))
    reference = backend("pytorch").prepare(detector)(inputs)
    for options in ORT_VARIANTS:
        points = backend("onnxruntime", **options).prepare(detector)(inputs)
        assert points.shape == (5, 3, 2) and points.dtype == np.float32
        assert np.abs(points - reference).max() < 1e-3, options
    # the points depend on the image: a test of agreement on constant outputs would prove nothing
    assert np.ptp(reference[:, :, 0], axis=0).max() > 1.0


def exact_points(detector, inputs: np.ndarray) -> np.ndarray:
    """The network's points computed in float64 (a contiguous double copy)."""
    network = copy.deepcopy(detector.network()).double().to(memory_format=torch.contiguous_format)
    with torch.no_grad():
        return network(torch.from_numpy(inputs).double()).numpy()


def test_onnxruntime_fp32_on_lightpointnet_is_as_exact_as_pytorch(tmp_path: Path) -> None:
    # Random weights give diffuse heatmaps with several far-apart peaks, where the soft-argmax is
    # most sensitive to rounding: PyTorch fp32 itself lands ~1e-3 px from the float64 result, and
    # ONNX Runtime's stand-alone HardSwish kernel (graph optimisation below "all", where it is not
    # fused into the conv) rounds a little differently, ~1.6e-3 px. So here ONNX Runtime must be as
    # close to float64 as 2e-3 px, and to PyTorch as 3e-3 px; the 1e-3 px agreement itself is
    # checked on the tiny net and on trained weights.
    detector = lightpointnet_detector(tmp_path)
    inputs = detector.preprocess(sketches(3, seed=7))
    exact = exact_points(detector, inputs)
    reference = backend("pytorch").prepare(detector)(inputs)
    for options in ORT_VARIANTS:
        points = backend("onnxruntime", **options).prepare(detector)(inputs)
        assert np.abs(points - exact).max() < 2e-3, options
        assert np.abs(points - reference).max() < 3e-3, options
    assert np.ptp(reference[:, :, 0], axis=0).max() > 1.0


@pytest.mark.skipif(not SHIPPED_LIGHTPOINTNET.is_file(), reason="no trained LightPointNet weights shipped yet")
def test_onnxruntime_fp32_agrees_with_pytorch_on_trained_lightpointnet(labelme_root: Path) -> None:
    detector = build_plugin("detector", {"name": "lightpointnet"})
    split = build_plugin("dataset", {"name": "labelme", "root": str(labelme_root), "split": "test"})
    inputs = detector.preprocess(np.stack([sample.image for sample in split]))
    reference = backend("pytorch").prepare(detector)(inputs)
    for options in ORT_VARIANTS:
        points = backend("onnxruntime", **options).prepare(detector)(inputs)
        assert np.abs(points - reference).max() < 1e-3, options


def test_export_is_cached_by_weights_hash(cache: Path) -> None:
    detector = tiny_detector(seed=2)
    network = detector.network()
    first = export_onnx(network)
    assert first.parent == cache / "onnx" and network_hash(network)[:16] in first.name
    stamp = first.stat().st_mtime_ns
    assert export_onnx(network) == first and first.stat().st_mtime_ns == stamp
    # the memory format is not part of the weights
    assert export_onnx(network.to(memory_format=torch.channels_last)) == first
    with torch.no_grad():
        next(network.parameters()).add_(1e-3)
    second = export_onnx(network)
    assert second != first and second.exists()


def test_export_hash_follows_the_forward_code(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util
    import sys

    def network_from(code: str, name: str) -> torch.nn.Module:
        path = tmp_path / f"{name}.py"
        path.write_text("import torch\n\nclass Net(torch.nn.Module):\n    def __init__(self):\n        super().__init__()\n"
                        "        self.conv = torch.nn.Conv2d(3, 3, 1)\n\n    def forward(self, x):\n        " + code + "\n")
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        monkeypatch.setitem(sys.modules, name, module)  # imported as any module is
        spec.loader.exec_module(module)
        torch.manual_seed(0)
        return module.Net()

    # the same module and class name, the same structure and weights: only the forward code differs,
    # as when the code is edited between two runs
    first = network_from("return self.conv(x)", "net_a")
    before = network_hash(first)
    second = network_from("return self.conv(x) * 2", "net_a")
    assert repr(first) == repr(second) and all(torch.equal(a, b) for a, b in zip(first.parameters(), second.parameters()))
    assert network_hash(second) != before


def test_export_graph_has_dynamic_batch_and_returns_points(cache: Path) -> None:
    model = onnx.load(str(export_onnx(tiny_detector().network())))
    (graph_input,), (graph_output,) = model.graph.input, model.graph.output
    assert (graph_input.name, graph_output.name) == (INPUT_NAME, OUTPUT_NAME)
    assert graph_input.type.tensor_type.shape.dim[0].dim_param == "batch"
    assert [d.dim_value for d in graph_output.type.tensor_type.shape.dim[1:]] == [3, 2]
    assert "Softmax" in {node.op_type for node in model.graph.node}  # the decode is in the graph


def test_onnxruntime_batches_of_any_size_match_single_images() -> None:
    detector = tiny_detector(seed=4)
    predict = backend("onnxruntime", threads=1).prepare(detector)
    inputs = detector.preprocess(sketches(4, seed=11))
    together = predict(inputs)
    alone = np.concatenate([predict(inputs[k : k + 1]) for k in range(4)])
    assert np.abs(together - alone).max() < 1e-3
    assert predict.threads == 1


@pytest.mark.parametrize("quant_format", ["qdq", "qoperator"])
def test_onnxruntime_int8_is_quantised_calibrated_and_cached(quant_format: str, labelme_root: Path) -> None:
    detector = tiny_detector(seed=5)
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 4}
    int8 = backend("onnxruntime", precision="int8", int8={"format": quant_format, "calibration": calibration})
    predict = int8.prepare(detector)
    ops = {node.op_type for node in onnx.load(str(predict.model)).graph.node}
    assert ("QuantizeLinear" in ops) if quant_format == "qdq" else ("QLinearConv" in ops)
    assert "Softmax" in ops
    test_split = build_plugin("dataset", {"name": "labelme", "root": str(labelme_root), "split": "test"})
    inputs = detector.preprocess(np.stack([sample.image for sample in test_split]))
    fp32 = backend("onnxruntime").prepare(detector)(inputs)
    error = np.abs(predict(inputs) - fp32)
    print(f"int8 {quant_format}: mean {error.mean():.3f} px, max {error.max():.3f} px from fp32")
    # random weights give several comparable heatmap peaks, which quantisation re-weighs: a few px
    assert 0 < error.max() and error.mean() < 5.0, error
    assert max_int8_weight(predict.model) <= NO_SATURATION
    stamp = predict.model.stat().st_mtime_ns
    assert int8.prepare(detector).model.stat().st_mtime_ns == stamp  # calibrated once


def max_int8_weight(model: Path) -> int:
    """The largest magnitude of any int8 weight tensor of a quantised model."""
    weights = [onnx.numpy_helper.to_array(init) for init in onnx.load(str(model)).graph.initializer
               if init.data_type == onnx.TensorProto.INT8 and np.prod(init.dims) > 1]
    assert weights
    return max(int(np.abs(w.astype(np.int32)).max()) for w in weights)


NO_SATURATION = 64
"""Without VNNI, x86 CPUs sum pairs of u8 activation × s8 weight products in saturating 16-bit lanes:
255·64·2 = 32640 fits, 255·127·2 does not. Weights within ±64 give the same points on every x86 CPU."""


def test_onnxruntime_int8_of_the_shipped_lightpointnet_keeps_its_points_without_saturating(labelme_root: Path) -> None:
    detector = build_plugin("detector", {"name": "lightpointnet"})
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 4}
    predict = backend("onnxruntime", precision="int8", int8={"calibration": calibration}).prepare(detector)
    test_split = build_plugin("dataset", {"name": "labelme", "root": str(labelme_root), "split": "test"})
    inputs = detector.preprocess(np.stack([sample.image for sample in test_split]))
    error = np.abs(predict(inputs) - backend("onnxruntime").prepare(detector)(inputs))
    assert error.mean() < 1.0 and error.max() < 2.0, error
    assert max_int8_weight(predict.model) <= NO_SATURATION


def test_onnxruntime_int8_of_the_rewritten_decoder_has_integer_convs_only(labelme_root: Path) -> None:
    detector = tiny_detector(seed=14)
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 2}
    predict = backend("onnxruntime", precision="int8",
                      int8={"format": "qoperator", "min_macs_share": 0.0, "calibration": calibration}).prepare(detector)
    graph = onnx.load(str(predict.model)).graph
    ops = [node.op_type for node in graph.node]
    # the 1×1 heatmap layer runs on each of the four phases before they are interleaved, and the
    # interleave of its three channels is a DepthToSpace: no transposed conv is left
    assert "ConvTranspose" not in ops and ops.count("DepthToSpace") == 1
    # every conv but the heatmap layer's four phase copies (kept float by default) is an integer conv
    weights = {init.name: init for init in graph.initializer}
    floats = [node for node in graph.node if node.op_type == "Conv"]
    assert len(floats) == 4 and ops.count("QLinearConv") >= 6
    assert all(tuple(weights[node.input[1]].dims) == (3, 16, 1, 1) for node in floats)


def test_onnxruntime_int8_leaves_the_layers_of_little_work_in_float(labelme_root: Path) -> None:
    # the tiny net's 11.4 M multiply-adds: the stem (3.5 M), the strided conv (2.4 M) and the decoder's four
    # phase convs (1.05 M each) carry 5 % or more; the depthwise and 1×1 convs and the heatmap layer's
    # four phase copies less
    detector = tiny_detector(seed=25)
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 2}
    predict = backend("onnxruntime", precision="int8",
                      int8={"format": "qoperator", "min_macs_share": 0.05, "calibration": calibration}).prepare(detector)
    ops = [node.op_type for node in onnx.load(str(predict.model)).graph.node]
    assert ops.count("QLinearConv") == 6 and ops.count("Conv") == 6 and ops.count("DepthToSpace") == 1
    with pytest.raises(ValueError, match="min_macs_share"):
        backend("onnxruntime", precision="int8", int8={"min_macs_share": 1.0, "calibration": calibration}).prepare(detector)


def test_onnxruntime_int8_can_leave_transposed_convs_in_float(labelme_root: Path) -> None:
    detector = tiny_detector(seed=6)
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 2}
    predict = backend("onnxruntime", precision="int8", deconv_as_conv=False,
                      int8={"ops": ["Conv"], "calibration": calibration}).prepare(detector)
    graph = onnx.load(str(predict.model)).graph
    producers = {out: node for node in graph.node for out in node.output}
    transposed = [node for node in graph.node if node.op_type == "ConvTranspose"]
    assert transposed
    for node in transposed:  # its weight is a float initializer, not a dequantised int8 one
        weight = node.input[1]
        assert weight not in producers or producers[weight].op_type != "DequantizeLinear"


@pytest.mark.parametrize("kernel, stride, padding", [(4, 2, 1), (2, 2, 0), (4, 4, 0), (6, 2, 2), (3, 1, 1)])
def test_transposed_conv_as_phase_convs_is_the_same_function(kernel: int, stride: int, padding: int) -> None:
    torch.manual_seed(kernel * 10 + stride)
    layer = torch.nn.ConvTranspose2d(5, 7, kernel, stride, padding)
    norm = torch.nn.BatchNorm2d(7).eval()
    with torch.no_grad():
        norm.running_mean.normal_()
        norm.running_var.uniform_(0.5, 2.0)
        norm.weight.uniform_(0.5, 1.5)
    x = torch.randn(2, 5, 6, 9)
    with torch.no_grad():
        expected = torch.relu(norm(layer(x)))
        rewritten = SubPixelConvTranspose(layer, norm, relu=True)(x)
    assert rewritten.shape == expected.shape
    assert torch.allclose(rewritten, expected, atol=1e-5)


def test_only_transposed_convs_that_double_exactly_are_rewritten() -> None:
    assert convertible(torch.nn.ConvTranspose2d(4, 4, 4, 2, 1))
    assert not convertible(torch.nn.ConvTranspose2d(4, 4, 3, 2, 1))  # kernel not a multiple of the stride
    assert not convertible(torch.nn.ConvTranspose2d(4, 4, 4, 2, 1, groups=2))
    assert not convertible(torch.nn.ConvTranspose2d(4, 4, 4, 2, 0))  # output 2H + 2


def test_a_heatmap_layer_after_a_whole_called_head_runs_on_each_phase() -> None:
    network = tiny_detector(seed=13).network()
    x = torch.from_numpy(to_input(sketches(2, seed=5)))
    folded = rewrite_transposed_convs(network, x[:1])
    stage = folded.head[0]
    assert isinstance(stage, SubPixelConvTranspose) and stage.after is not None and stage.channels == 3
    assert all(isinstance(layer, torch.nn.Identity) for layer in list(folded.head)[1:])
    with torch.no_grad():
        assert torch.allclose(folded(x), network(x), atol=1e-4)
    # without an example input nothing tells whether the head is called as a whole: the layer stays
    assert isinstance(rewrite_transposed_convs(network).head[3], torch.nn.Conv2d)


def test_a_head_stepped_through_with_skips_keeps_its_heatmap_layer() -> None:
    network = LightPointNetSkip(deconv_width=32).eval()
    with torch.no_grad():
        for skip in network.skips:  # non-zero skips, so that folding the layer past them would show
            skip.weight.normal_(0.0, 0.1)
    x = torch.from_numpy(to_input(sketches(2, seed=6)))
    rewritten = rewrite_transposed_convs(network, x[:1])
    assert isinstance(rewritten.head[-1], torch.nn.Conv2d)
    assert all(stage.after is None for stage in rewritten.modules() if isinstance(stage, SubPixelConvTranspose))
    with torch.no_grad():
        assert torch.allclose(rewritten(x), network(x), atol=1e-3)


def test_rewrite_keeps_the_true_macs_and_folds_norm_and_relu() -> None:
    network = tiny_detector(seed=12).network()
    rewritten = rewrite_transposed_convs(network)
    assert not any(isinstance(m, torch.nn.ConvTranspose2d) for m in rewritten.modules())
    assert any(isinstance(m, torch.nn.ConvTranspose2d) for m in network.modules())  # the original is untouched
    before, after = count_complexity(network)["macs"], count_complexity(rewritten)["macs"]
    head_norm = 2 * 16 * 64 * 64  # the folded batch norm after the transposed conv (16 channels at 64×64)
    assert after == before - head_norm


def test_pytorch_channels_last_agrees_and_leaves_the_detector_alone() -> None:
    detector = tiny_detector(seed=8)
    inputs = detector.preprocess(sketches(3, seed=17))
    reference = backend("pytorch").prepare(detector)(inputs)
    predict = backend("pytorch", channels_last=True).prepare(detector)
    assert np.abs(predict(inputs) - reference).max() < 1e-3
    first_weight = lambda network: next(p for p in network.parameters() if p.dim() == 4)  # noqa: E731
    assert first_weight(predict.network).is_contiguous(memory_format=torch.channels_last)
    assert first_weight(detector.network()).is_contiguous()
    # a detector keeping its module channels_last still runs plain (contiguous) eager on pytorch fp32
    detector.network().to(memory_format=torch.channels_last)
    plain = backend("pytorch").prepare(detector)
    assert first_weight(plain.network).is_contiguous()
    assert np.abs(plain(inputs) - reference).max() < 1e-3


@pytest.mark.skipif(not bf16_supported(), reason="this CPU has no bf16 kernels")
def test_pytorch_bf16_runs_in_bf16_and_stays_close() -> None:
    detector = tiny_detector(seed=9)
    inputs = detector.preprocess(sketches(4, seed=19))
    reference = backend("pytorch").prepare(detector)(inputs)
    points = backend("pytorch", precision="bf16", channels_last=True).prepare(detector)(inputs)
    assert points.dtype == np.float32
    # random weights give several comparable heatmap peaks, which bf16 rounding re-weighs: a few px
    error = np.abs(points - reference)
    assert 0 < error.max() and error.mean() < 5.0, error


def test_onnxruntime_instances_share_a_batch_and_give_the_points_of_one_session(labelme_root: Path) -> None:
    detector = tiny_detector(seed=8)
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 2}
    crops = sketches(5, seed=9)  # an odd batch: unequal shares
    for precision in ("fp32", "int8"):
        one = backend("onnxruntime", precision=precision, threads=2, int8={"calibration": calibration})
        two = backend("onnxruntime", precision=precision, threads=2, instances=2, int8={"calibration": calibration})
        single, shared = one.prepare_images(detector), two.prepare_images(detector)
        assert shared.threads == 2 and len(two.prepare(detector).sessions) == 2
        np.testing.assert_allclose(shared(crops), single(crops), atol=1e-4)
        np.testing.assert_allclose(shared(crops[:1]), single(crops[:1]), atol=1e-4)
    with pytest.raises(ConfigError, match="instances=0: expected an integer >= 1"):
        backend("onnxruntime", instances=0)


def test_unknown_precision_is_refused_with_the_choices() -> None:
    with pytest.raises(ValueError, match="backend.precision='fp16': expected one of 'fp32', 'int8'"):
        backend("onnxruntime", precision="fp16").prepare(tiny_detector())
    with pytest.raises(ValueError, match="fp16, int8"):
        backend("tensorrt", precision="fp32").prepare(tiny_detector())


@pytest.mark.skipif(not missing_requirements(), reason="TensorRT can run here")
def test_tensorrt_is_unavailable_here_and_says_why() -> None:
    for precision in ("fp16", "int8"):
        with pytest.raises(BackendUnavailable) as caught:
            backend("tensorrt", precision=precision).prepare(tiny_detector())
        message = str(caught.value)
        if importlib.util.find_spec("tensorrt") is None:
            assert "'tensorrt' Python package is not installed" in message
        if not torch.cuda.is_available():
            assert "no CUDA device" in message


@pytest.mark.skipif(bool(missing_requirements()), reason="needs a CUDA device, tensorrt and onnxruntime-gpu")
def test_tensorrt_fp16_agrees_with_pytorch() -> None:
    detector = tiny_detector(seed=10)
    inputs = detector.preprocess(sketches(2, seed=23))
    reference = backend("pytorch").prepare(detector)(inputs)
    points = backend("tensorrt").prepare(detector)(inputs)
    assert np.abs(points - reference).max() < 0.5


def test_measure_speed_of_a_real_predictor_records_design_names_and_threads() -> None:
    detector = tiny_detector(seed=15)
    predict = backend("onnxruntime", threads=1).prepare(detector)
    speed = measure_speed(predict, detector.preprocess(sketches(1, seed=29)), warmup=2, repeats=6, batch=4)
    assert set(speed) == {"latency_ms.p50", "latency_ms.p95", "throughput_fps.b4", "threads"}
    assert 0 < speed["latency_ms.p50"] <= speed["latency_ms.p95"]
    assert speed["throughput_fps.b4"] > 0 and speed["threads"] == 1.0


def test_measure_speed_stops_at_its_time_budget_and_shows_its_progress(capsys: pytest.CaptureFixture[str]) -> None:
    detector = tiny_detector(seed=15)
    network = backend("onnxruntime", threads=1).prepare(detector)
    calls: list[int] = []

    def predict(inputs: np.ndarray) -> np.ndarray:
        calls.append(len(inputs))
        time.sleep(0.02)  # every call takes at least this long, so the budget allows at most 0.1 / 0.02 timed calls
        return network(inputs)

    speed = measure_speed(predict, detector.preprocess(sketches(1, seed=29)), warmup=1, repeats=1000, batch=4,
                          budget_s=0.1, label="speed of the tiny net")
    assert speed["latency_ms.p50"] >= 20.0
    assert 1 + 1 <= calls.count(1) <= 1 + 6 and 1 + 1 <= calls.count(4) <= 1 + 6  # warm-up and timed calls
    assert "speed of the tiny net" in capsys.readouterr().err



IMAGE_VARIANTS: tuple[tuple[str, dict[str, object]], ...] = (
    ("pytorch", {}),
    ("pytorch", {"channels_last": True}),
    ("onnxruntime", {"deconv_as_conv": False}),
    ("onnxruntime", {}),
)


def test_the_image_path_gives_the_points_of_preprocess_then_the_network() -> None:
    detector = tiny_detector(seed=21)
    crops = sketches(4, seed=37)
    for name, options in IMAGE_VARIANTS:
        plain = backend(name, **options)
        reference = plain.prepare(detector)(detector.preprocess(crops))
        image_path = plain.prepare_images(detector)
        assert np.array_equal(image_path.preprocess(crops), crops)  # the crops go to the backend as they are
        assert np.abs(image_path(crops) - reference).max() < 1e-3, (name, options)
    with pytest.raises(ValueError, match="uint8 N×256×256×3"):
        image_path(crops[:, :128])


@pytest.mark.skipif(not SHIPPED_LIGHTPOINTNET.is_file(), reason="no trained LightPointNet weights shipped yet")
def test_the_image_path_of_trained_lightpointnet_gives_its_points_on_real_crops(labelme_root: Path) -> None:
    detector = build_plugin("detector", {"name": "lightpointnet"})
    split = build_plugin("dataset", {"name": "labelme", "root": str(labelme_root), "split": "test"})
    crops = np.stack([sample.image for sample in split])
    for name, options in IMAGE_VARIANTS:
        plain = backend(name, **options)
        reference = plain.prepare(detector)(detector.preprocess(crops))
        assert np.abs(plain.prepare_images(detector)(crops) - reference).max() < 1e-3, (name, options)


def test_a_detector_without_a_known_normalisation_keeps_preprocess_on_the_host() -> None:
    detector = tiny_detector(seed=22)
    detector.normalisation = lambda: None  # its preprocess is something else
    crops = sketches(2, seed=41)
    for name in ("pytorch", "onnxruntime"):
        image_path = backend(name).prepare_images(detector)
        assert image_path.preprocess(crops).dtype == np.float32
        assert np.abs(image_path(crops) - backend(name).prepare(detector)(detector.preprocess(crops))).max() < 1e-3


def test_the_image_export_takes_uint8_crops_with_a_dynamic_batch(cache: Path) -> None:
    detector = tiny_detector(seed=23)
    path = export_onnx(ImageInput(detector.network(), *detector.normalisation()))
    (graph_input,) = onnx.load(str(path)).graph.input
    assert graph_input.type.tensor_type.elem_type == onnx.TensorProto.UINT8
    assert graph_input.type.tensor_type.shape.dim[0].dim_param == "batch"
    assert [d.dim_value for d in graph_input.type.tensor_type.shape.dim[1:]] == [256, 256, 3]
    assert path != export_onnx(detector.network())


def test_onnxruntime_int8_of_the_image_path_is_calibrated_on_crops(labelme_root: Path) -> None:
    detector = tiny_detector(seed=24)
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 4}
    int8 = backend("onnxruntime", precision="int8", int8={"calibration": calibration}).prepare_images(detector)
    ops = {node.op_type for node in onnx.load(str(int8.infer.model)).graph.node}
    assert "QuantizeLinear" in ops and "Cast" in ops
    crops = sketches(3, seed=43)
    error = np.abs(int8(crops) - backend("onnxruntime").prepare_images(detector)(crops))
    # random weights give comparable heatmap peaks, of which rounding may pick another for a point or two
    # (the shipped network's int8 points are held within 1 px above)
    assert 0 < error.max() and np.median(error) < 1.0, error
