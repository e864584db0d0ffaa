"""The refiner axis: discovery, the no-op default, the patch refiner in a run, and its training on drawn edges."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Refiner
from benchbench.core.registry import AXES, find_plugins, get_plugin_class
from benchbench.nn.checkpoints import CheckpointMeta, read_checkpoint, save_checkpoint
from benchbench.nn.refiner import PatchRefinerNet
from benchbench.run.pipeline import Loop
from benchbench.run.runner import make_predict
from benchbench.train.cli import main as train_main
from support.images import EDGE_XS, edge_image
from support.inprocess import run_once

SHIPPED = get_plugin_class("refiner", "patch").shipped_weights


def test_refiners_are_found_through_their_entry_point_group() -> None:
    refs = {r.name: r for r in find_plugins("refiner")}
    assert {"none", "patch"} <= set(refs)
    assert refs["patch"].group == AXES["refiner"][0] == "benchbench.refiners"
    assert refs["patch"].distribution == "benchbench"
    assert issubclass(get_plugin_class("refiner", "patch"), Refiner)


def test_refiner_none_gives_the_rows_of_a_loop_without_a_refiner(labelme_root: Path) -> None:
    samples = list(build_plugin("dataset", {"name": "labelme", "root": str(labelme_root)}))
    detector = build_plugin("detector", {"name": "template_line"})
    detector.fit(list(build_plugin("dataset", {"name": "labelme", "root": str(labelme_root), "split": "train"})))

    def rows(refiner: Refiner | None) -> list[dict]:
        loop = Loop(roi=build_plugin("roi", {"name": "ground_truth"}), detector=detector,
                    tracker=build_plugin("tracker", {"name": "none"}), refiner=refiner,
                    predict=make_predict(detector, build_plugin("backend", {"name": "pytorch"})), batch_size=4)
        return loop.run(samples)

    plain, refined = rows(None), rows(build_plugin("refiner", {"name": "none"}))
    assert len(plain) == 6
    pd.testing.assert_frame_equal(pd.DataFrame(plain), pd.DataFrame(refined))


def test_the_default_run_has_no_refiner_figures(labelme_root: Path, tmp_path: Path) -> None:
    record = run_once(tmp_path, "dataset=labelme", f"dataset.root={labelme_root}", "detector=template_line",
                      "tracker=none")
    assert record.status == "ok", record.error
    assert record.axes["refiner"] == "none"
    assert not any(key.startswith("refiner.") for key in record.metrics)


@pytest.mark.skipif(not SHIPPED.is_file(), reason="no shipped patch refiner weights")
def test_the_shipped_refiner_is_counted_keyed_and_keeps_nan_points(labelme_root: Path, tmp_path: Path) -> None:
    overrides = ["dataset=labelme", f"dataset.root={labelme_root}", "detector=template_line", "tracker=none"]
    plain = run_once(tmp_path / "plain", *overrides)
    refined = run_once(tmp_path / "refined", *overrides, "refiner=patch")
    assert plain.status == refined.status == "ok", refined.error
    refiner = build_plugin("refiner", {"name": "patch"})
    own = refiner.complexity()
    assert refined.metrics["refiner.params"] == own["params"] > 0
    # template_line counts no MACs of its own: the run's are the refiner's
    assert "macs" not in plain.metrics
    assert refined.metrics["macs"] == own["macs"] > 0
    assert refined.fingerprints["refiner"] == refiner.fingerprint() != ""
    assert refined.key != plain.key
    points = np.array([[[100.0, 160.0], [np.nan, np.nan], [180.0, 160.0]]], np.float32)
    out = refiner.refine(edge_image()[None], points)
    assert np.isnan(out[0, 1]).all() and np.isfinite(out[0, [0, 2]]).all()


def train_on_drawn_edges(root: Path, out: Path, *extra: str) -> int:
    """The training command on the hand-drawn LabelMe stills with a tiny network."""
    return train_main(["refiner=patch", "dataset.name=labelme", f"dataset.root={root}", "val_split=test",
                       "patch=16", "width=8", "hidden=32", "jitter_px=3", "swing_shifts=0", "corrupt_fraction=0",
                       "batch=4", "lr=0.01", "milestones=[]", "threads=1", f"run_dir={out}", *extra])


def test_the_training_command_runs_a_step_and_resumes(labelme_root: Path, tmp_path: Path) -> None:
    assert train_on_drawn_edges(labelme_root, tmp_path, "max_steps=1") == 0
    first = read_checkpoint(tmp_path / "last.pt")["train_state"]
    assert first["step"] == 1 and first["epoch"] == 1
    assert train_on_drawn_edges(labelme_root, tmp_path, "max_steps=2") == 0
    state = read_checkpoint(tmp_path / "last.pt")["train_state"]
    assert state["step"] == 2 and [h["epoch"] for h in state["history"]] == [1, 2]
    assert state["history"][0] == first["history"][0]
    with pytest.raises(SystemExit, match="other options"):
        train_on_drawn_edges(labelme_root, tmp_path, "max_steps=3", "jitter_px=4")


@pytest.mark.slow
def test_a_refiner_trained_on_drawn_edges_moves_points_towards_them(labelme_root: Path, tmp_path: Path) -> None:
    torch.manual_seed(0)
    train_on_drawn_edges(labelme_root, tmp_path, "max_steps=150", "epochs=150")
    refiner = build_plugin("refiner", {"name": "patch", "weights": str(tmp_path / "best.pt")})
    assert isinstance(refiner.net, PatchRefinerNet) and refiner.net.patch == 16
    # test images are shifted where no training image is; the points start 2.5 px beside their edges
    shifts = np.array([-4, 5, 8])
    images = np.stack([edge_image(int(s)) for s in shifts])
    truth = np.array([[[x + s - 0.5, 160.0] for x in EDGE_XS] for s in shifts], np.float32)
    for offset in (-2.5, 2.5):
        start = truth + np.array([offset, 0.0], np.float32)
        refined = refiner.refine(images, start)
        before = np.abs(start[..., 0] - truth[..., 0]).mean()
        after = np.abs(refined[..., 0] - truth[..., 0]).mean()
        assert after < 0.6 * before, (offset, after)


def test_the_refiner_on_onnx_runtime_gives_the_points_of_pytorch(tmp_path: Path) -> None:
    torch.manual_seed(1)
    net = PatchRefinerNet(patch=16, width=8, hidden=16)
    torch.nn.init.normal_(net.offsets.head[-1].weight, std=5.0)
    weights = save_checkpoint(tmp_path / "refiner.pt", net, CheckpointMeta(
        plugin="patch", axis="refiner", network_class="", input_shape=(3, 16, 16),
        config={"patch": 16, "width": 8, "hidden": 16}))
    images = np.stack([edge_image(shift) for shift in (-3, 0, 4)])
    points = np.array([[[x + 1.3, 150.0 + k] for x in EDGE_XS] for k in range(3)], np.float32)
    on = {runtime: build_plugin("refiner", {"name": "patch", "weights": str(weights), "runtime": runtime}).refine(images, points)
          for runtime in ("pytorch", "onnxruntime")}
    assert np.abs(on["pytorch"] - points).max() > 0.1
    np.testing.assert_allclose(on["onnxruntime"], on["pytorch"], atol=1e-4)
