"""The MAC counter against hand-computed layers, torch's own counter and the authors' published figures; Tab. 5 from records."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from benchbench.nn.complexity import NORM_MACS_PER_ELEMENT, count_complexity, detector_complexity
from benchbench.records.files import record_path, write_record
from benchbench.records.record import RunRecord
from benchbench.records.table import load_records
from benchbench.report.cli import main as report_main
from benchbench.report.tab5 import precision_changes, tab5
from support.tiny_detectors import TinyPointNet, tiny_detector


def macs(layer: nn.Module, shape: tuple[int, ...]) -> float:
    return count_complexity(layer, shape)["macs"]


def test_convolution() -> None:
    # 3→8 channels, 3×3, stride 2 on 32×32: 8 outputs of 16×16, each 3·3·3 multiply-adds
    assert macs(nn.Conv2d(3, 8, 3, stride=2, padding=1), (1, 3, 32, 32)) == 8 * 16 * 16 * (3 * 3 * 3)


def test_depthwise_convolution() -> None:
    # groups = channels: each of the 8·16·16 outputs sees one input channel through 3×3 weights
    assert macs(nn.Conv2d(8, 8, 3, padding=1, groups=8), (1, 8, 16, 16)) == 8 * 16 * 16 * 9


def test_stride2_transposed_convolution_is_not_charged_s_squared() -> None:
    layer = nn.ConvTranspose2d(8, 4, 4, stride=2, padding=1)
    counted = count_complexity(layer, (1, 8, 16, 16))
    # every one of the 8·16·16 inputs is scattered through 4·4·4 weights (4 outputs, 4×4 kernel)
    true = 8 * 16 * 16 * (4 * 4 * 4)
    assert counted["macs"] == true
    # charging the 4×32×32 outputs 8·4·4 each, as the paper's counter did, is s² = 4 times that
    assert counted["macs.paper_counter"] == 4 * 32 * 32 * (8 * 4 * 4) == 4 * true


def test_transposed_convolution_by_brute_force() -> None:
    # a direct scatter implementation, checked against torch, counting the products it makes
    layer = nn.ConvTranspose2d(2, 3, 3, stride=2, padding=1, bias=False)
    x = torch.randn(1, 2, 5, 4)
    w = layer.weight.detach()
    (k, _), (s, _), (p, _) = layer.kernel_size, layer.stride, layer.padding
    full = torch.zeros(3, (5 - 1) * s + k, (4 - 1) * s + k)
    products = 0
    for ci in range(2):
        for i in range(5):
            for j in range(4):
                for co in range(3):
                    full[co, i * s : i * s + k, j * s : j * s + k] += x[0, ci, i, j] * w[ci, co]
                    products += k * k
    expected = layer(x)[0].detach()
    assert torch.allclose(full[:, p : p + expected.shape[1], p : p + expected.shape[2]], expected, atol=1e-5)
    assert macs(layer, tuple(x.shape)) == products


def test_linear_counts_every_output_element() -> None:
    assert macs(nn.Linear(10, 6), (1, 10)) == 10 * 6
    assert macs(nn.Linear(10, 6), (1, 5, 10)) == 5 * 10 * 6


def test_batch_norm_counts_per_element() -> None:
    assert macs(nn.BatchNorm2d(8), (1, 8, 16, 16)) == NORM_MACS_PER_ELEMENT * 8 * 16 * 16


def test_flops_are_twice_macs_and_counts_are_per_image() -> None:
    network = TinyPointNet()
    one = count_complexity(network, (1, 3, 256, 256))
    two = count_complexity(network, (2, 3, 256, 256))
    assert one == two
    assert one["flops"] == 2 * one["macs"]
    assert one["params"] == sum(p.numel() for p in network.parameters())


def test_agrees_with_torch_flop_counter_on_convolutions() -> None:
    # torch's counter charges conv/transposed-conv/linear only (2 FLOPs per MAC): ours less the norms
    network = TinyPointNet().eval()
    shape = (1, 3, 256, 256)
    norm_elements = []
    hooks = [m.register_forward_hook(lambda _m, _i, out: norm_elements.append(out.numel()))
             for m in network.modules() if isinstance(m, nn.BatchNorm2d)]
    with FlopCounterMode(display=False) as counter, torch.no_grad():
        network(torch.zeros(shape))
    for hook in hooks:
        hook.remove()
    ours = count_complexity(network, shape)["macs"] - NORM_MACS_PER_ELEMENT * sum(norm_elements)
    assert ours == counter.get_total_flops() / 2


def test_counting_leaves_the_network_as_it_was() -> None:
    network = TinyPointNet().train()
    before = {k: v.clone() for k, v in network.state_dict().items()}
    count_complexity(network)
    assert network.training
    assert all(torch.equal(before[k], v) for k, v in network.state_dict().items())


def test_learned_detector_complexity_counts_its_network() -> None:
    detector = tiny_detector()
    assert detector_complexity(detector) == count_complexity(detector.network(), (1, 3, 256, 256))


@pytest.mark.parametrize(
    "module, cls, params, true_macs, paper_counter",
    [
        # the authors' code measures 2,859,643 params and 1.43 G true MACs; Tab. 5 printed 5.51 G
        ("benchbench.nn.lightpointnet", "LightPointNet", 2.86e6, 1.43e9, 5.51e9),
        # the authors' code: 33,996,099 params and 7.25 G true MACs; Tab. 5 printed 12.90 G
        ("benchbench.nn.poseresnet", "PoseResNet", 34.00e6, 7.25e9, 12.90e9),
    ],
)
def test_detector_networks_match_the_measured_figures(module: str, cls: str, params: float, true_macs: float,
                                                       paper_counter: float) -> None:
    import importlib

    network = getattr(importlib.import_module(module), cls)()
    counted = count_complexity(network, (1, 3, 256, 256))
    assert counted["params"] == pytest.approx(params, rel=0.002)
    assert counted["macs"] == pytest.approx(true_macs, rel=0.002)
    assert counted["macs.paper_counter"] == pytest.approx(paper_counter, rel=0.002)


# --- Tab. 5 from records ---------------------------------------------------------------------

def write_run(out: Path, key: str, detector: str, backend: str, precision: str, status: str = "ok",
              options: dict | None = None, **metrics: float) -> None:
    """A record shaped as the runner writes it: axes, the resolved backend config, metrics."""
    record = {
        "key": key,
        "status": status,
        "axes": {"detector": detector, "backend": backend, "dataset": "labelme", "corruption": "none",
                 "roi": "ground_truth", "tracker": "none"},
        "config": {"backend": {"name": backend, "precision": precision, **(options or {})},
                   "dataset": {"name": "labelme", "split": "test"}, "corruption": {"name": "none", "severity": 3},
                   "limit": None},
        "metrics": metrics if status == "ok" else {},
    }
    if status != "ok":
        record["error"] = "tensorrt needs a CUDA device: no CUDA device is visible"
    write_record(record_path(out, key), RunRecord(**record))


@pytest.fixture
def tab5_records(tmp_path: Path) -> Path:
    size = {"params": 2.86e6, "macs": 1.43e9, "flops": 2.86e9, "macs.paper_counter": 5.51e9}
    write_run(tmp_path, "a", "lightpointnet", "pytorch", "fp32", **size, **{"throughput_fps.b16": 40.0,
              "latency_ms.p50": 25.0, "bin_0_1.mean3": 0.70})
    write_run(tmp_path, "b", "lightpointnet", "onnxruntime", "fp32", **size, **{"throughput_fps.b16": 60.0,
              "latency_ms.p50": 18.0, "bin_0_1.mean3": 0.70})
    write_run(tmp_path, "c", "lightpointnet", "onnxruntime", "int8", **size, **{"throughput_fps.b16": 50.0,
              "latency_ms.p50": 20.0, "bin_0_1.mean3": 0.64})
    write_run(tmp_path, "d", "lightpointnet", "tensorrt", "int8", status="unavailable")
    write_run(tmp_path, "e", "template_line", "pytorch", "fp32", **{"throughput_fps.b16": 18.0, "bin_0_1.mean3": 0.3})
    return tmp_path


def test_tab5_rows_detector_backend_precision_with_sizes_and_fps(tab5_records: Path) -> None:
    table = tab5(load_records([tab5_records]))
    assert list(table.index) == [("lightpointnet", "onnxruntime", "fp32"), ("lightpointnet", "onnxruntime", "int8"),
                                 ("lightpointnet", "pytorch", "fp32"), ("template_line", "–", "–")]
    row = table.loc[("lightpointnet", "onnxruntime", "int8")]
    assert (row["n"], row["params"], row["macs"], row["fps.throughput"]) == (1, 2.86e6, 1.43e9, 50.0)
    # no network: no backend, precision or sizes, but its frame rate
    assert table.loc[("template_line", "–", "–"), "fps.throughput"] == 18.0
    assert table.loc[("template_line", "–", "–"), ["params", "flops"]].isna().all()
    latency = tab5(load_records([tab5_records]), fps="latency")
    assert latency.loc[("lightpointnet", "onnxruntime", "fp32"), "fps.latency"] == pytest.approx(1000 / 18.0)


def test_tab5_shows_unavailable_runs_only_when_asked(tab5_records: Path) -> None:
    table = tab5(load_records([tab5_records]), include_all=True)
    assert table.loc[("lightpointnet", "tensorrt", "int8"), "status"] == "unavailable"
    assert pd.isna(table.loc[("lightpointnet", "tensorrt", "int8"), "fps.throughput"])


def test_precision_change_is_against_pytorch_fp32_on_the_same_data(tab5_records: Path) -> None:
    table = precision_changes(load_records([tab5_records])).droplevel(["dataset", "corruption", "tracker"])
    assert table.loc[("lightpointnet", "onnxruntime int8"), "Δ bin_0_1.mean3"] == pytest.approx(-0.06)
    assert table.loc[("lightpointnet", "onnxruntime fp32"), "Δ bin_0_1.mean3"] == pytest.approx(0.0)
    assert table.loc[("lightpointnet", "onnxruntime int8"), "n"] == 1
    assert pd.isna(table.loc[("template_line", "–"), "Δ bin_0_1.mean3"])  # no network: nothing to compare


def test_runs_of_different_backend_options_are_told_apart(tmp_path: Path) -> None:
    for key, method, share in (("m", "minmax", 0.64), ("p", "percentile", 0.68)):
        write_run(tmp_path, key, "lightpointnet", "onnxruntime", "int8", options={"int8": {"method": method}},
                  **{"bin_0_1.mean3": share, "params": 2.86e6})
    write_run(tmp_path, "r", "lightpointnet", "pytorch", "fp32", **{"bin_0_1.mean3": 0.70, "params": 2.86e6})
    table = precision_changes(load_records([tmp_path])).droplevel(["dataset", "corruption", "tracker"])
    assert table.loc[("lightpointnet", "onnxruntime int8 int8.method=percentile"), "Δ bin_0_1.mean3"] == \
        pytest.approx(-0.02)
    assert table.loc[("lightpointnet", "onnxruntime int8 int8.method=minmax"), "Δ bin_0_1.mean3"] == \
        pytest.approx(-0.06)


def test_report_command_writes_tab5(tab5_records: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tab5_records / "report"
    assert report_main([str(tab5_records), "--table", "tab5", "--out", str(out)]) == 0
    header, _, *rows = (out / "tab5.md").read_text().splitlines()
    assert header == "| detector | backend | precision | n | params (M) | MACs (G) | FLOPs (G) " \
        "| Tab. 5 counter (G) | FPS (batch 16) |"
    assert rows[-1] == "| template_line | – | – | 1 | – | – | – | – | 18.0 |"  # not a row of dashes
    assert "tensorrt" not in "".join(rows)  # unavailable: only with --all
    assert "**60.0**" in rows[0]  # the fastest in bold, one decimal
    assert "lightpointnet" in capsys.readouterr().out
