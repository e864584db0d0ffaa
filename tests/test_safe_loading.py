"""Loading never runs code: every checkpoint is read weights-only, a pickled payload is refused with one
line naming the file and never runs; legitimate checkpoints still load; broken cached models are rebuilt."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest
import torch

from benchbench.core.config import build_plugin
from benchbench.core.registry import get_plugin_class
from benchbench.deploy.export import export_onnx
from benchbench.nn.checkpoints import (
    CheckpointMeta, checkpoint_meta, main as checkpoints_main, read_checkpoint, save_checkpoint,
)
from benchbench.nn.lightpointnet import LightPointNet
from benchbench.nn.safe_load import CheckpointRefused
from benchbench.training.detector import detector_config, train
from support.inprocess import run_once
from support.tiny_detectors import tiny_detector

SHIPPED = get_plugin_class("detector", "lightpointnet").shipped_weights


class Payload:
    """Unpickled, it would create the file `marker` (it pickles as a call of open())."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (open, (str(self.marker), "w"))


@pytest.fixture
def hostile(tmp_path: Path) -> tuple[Path, Path]:
    """A real LightPointNet checkpoint carrying a payload, and the file the payload would create."""
    marker = tmp_path / "payload-ran"
    path = tmp_path / "hostile.pt"
    weights = {k: v.clone() for k, v in LightPointNet().state_dict().items()}
    meta = {"detector": "lightpointnet", "network_class": "benchbench.nn.lightpointnet.LightPointNet",
            "input_shape": (3, 256, 256)}
    torch.save({"meta": meta, "state_dict": weights, "extra": Payload(marker)}, path)
    return path, marker


def test_a_payload_in_detector_weights_is_refused_and_does_not_run(hostile: tuple[Path, Path]) -> None:
    path, marker = hostile
    with pytest.raises(CheckpointRefused) as caught:
        build_plugin("detector", {"name": "lightpointnet", "weights": str(path)})
    message = str(caught.value)
    assert str(path) in message and "\n" not in message and "GLOBAL" in message
    assert not marker.exists()


def test_a_payload_fails_the_run_with_one_line(hostile: tuple[Path, Path], labelme_root: Path, tmp_path: Path) -> None:
    path, marker = hostile
    record = run_once(tmp_path / "results", "dataset=labelme", f"dataset.root={labelme_root}", "dataset.split=test",
                      "detector=lightpointnet", f"detector.weights={path}")
    assert record.status == "failed"
    assert record.error.startswith(f"CheckpointRefused: checkpoint {path} refused") and "\n" not in record.error
    assert not marker.exists()


def test_checkpoints_show_refuses_a_payload_in_one_line(hostile: tuple[Path, Path],
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    path, marker = hostile
    assert checkpoints_main(["show", str(path)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("benchbench.nn.checkpoints: checkpoint") and str(path) in err and "\n" not in err
    assert not marker.exists()


def test_a_payload_in_roi_weights_is_refused(hostile: tuple[Path, Path]) -> None:
    path, marker = hostile
    locator = build_plugin("roi", {"name": "yolov3_tiny", "weights": str(path)})
    with pytest.raises(CheckpointRefused, match=str(path)):
        locator.detect(np.zeros((1080, 1920, 3), np.uint8))
    assert not marker.exists()


def test_a_payload_in_the_resume_file_stops_training(hostile: tuple[Path, Path], tmp_path: Path) -> None:
    path, marker = hostile
    out = tmp_path / "train"
    out.mkdir()
    (out / "last.pt").write_bytes(path.read_bytes())
    with pytest.raises(SystemExit, match=r"benchbench.train: checkpoint .*last.pt refused"):
        train(detector_config(["detector=lightpointnet", f"out={out}"]))
    assert not marker.exists()


def test_a_payload_in_the_roi_resume_file_stops_its_training(hostile: tuple[Path, Path], tmp_path: Path) -> None:
    import benchbench.training.roi as train_roi

    path, marker = hostile
    (tmp_path / "last.pt").write_bytes(path.read_bytes())
    with pytest.raises(SystemExit, match=r"benchbench.train.roi: checkpoint .*last.pt refused"):
        train_roi.train(train_roi.roi_config([f"run_dir={tmp_path}"]))
    assert not marker.exists()


def test_garbage_is_refused_naming_the_file(tmp_path: Path) -> None:
    path = tmp_path / "garbage.pt"
    path.write_bytes(b"\x80\x04not a checkpoint at all" * 10)
    with pytest.raises(CheckpointRefused, match=str(path)):
        read_checkpoint(path)


def test_the_shipped_weights_load_weights_only() -> None:
    payload = read_checkpoint(SHIPPED)
    assert checkpoint_meta(payload).plugin == "lightpointnet" and payload["state_dict"]


def test_a_resume_checkpoint_with_optimiser_state_and_history_loads_weights_only(tmp_path: Path) -> None:
    net = tiny_detector(seed=1).network().train()
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    net(torch.randn(1, 3, 256, 256)).sum().backward()
    optimizer.step()
    state = {"epoch": 1, "step": 1, "best": {"main": {"err_px_mean.mean3": 2.5}}, "spent": {"main": 1.5},
             "history": [{"epoch": 1, "stage": "main", "loss": 0.5, "val": {"err_px_mean.mean3": 2.5}}]}
    meta = CheckpointMeta(plugin="lightpointnet", network_class="", input_shape=(3, 256, 256),
                          train={"config": {"profile": {"lr": 1e-3, "milestones": [0.5]}}, "command": "x"})
    path = save_checkpoint(tmp_path / "last.pt", net, meta, train_state=state, stage="main",
                           optimizer=optimizer.state_dict())
    stored = read_checkpoint(path)
    assert stored["train_state"] == state and stored["stage"] == "main"
    assert stored["meta"]["train"]["config"]["profile"]["milestones"] == [0.5]
    restored = torch.optim.Adam(tiny_detector(seed=2).network().parameters(), lr=1e-3)
    restored.load_state_dict(stored["optimizer"])
    assert restored.state_dict()["state"][0]["step"] == 1


def test_a_cached_onnx_file_that_does_not_load_is_rebuilt(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("BENCHBENCH_CACHE", str(tmp_path / "cache"))
    network = tiny_detector(seed=3).network()
    path = export_onnx(network)
    path.write_bytes(b"not an onnx model")
    assert export_onnx(network) == path
    onnx.checker.check_model(str(path))
