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
from benchbench.nn.detector import to_input
from benchbench.nn.refiner import PatchRefinerNet
from benchbench.run.pipeline import Loop
from benchbench.run.runner import make_predict
from benchbench.training.cascade import cascade_centres, cascade_file
from benchbench.training.splits import load_split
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


def test_a_run_without_a_refiner_has_no_refiner_figures_and_the_default_refines(labelme_root: Path, tmp_path: Path) -> None:
    data = ["dataset=labelme", f"dataset.root={labelme_root}", "detector=template_line", "tracker=none"]
    record = run_once(tmp_path / "plain", *data, "refiner=none")
    assert record.status == "ok", record.error
    assert record.axes["refiner"] == "none"
    assert not any(key.startswith("refiner.") for key in record.metrics)
    default = run_once(tmp_path / "default", *data)
    assert default.status == "ok" and default.axes["refiner"] == "patch" and default.metrics["refiner.params"] > 0


def test_pipeline_paper_is_lightpointnet_without_a_refiner_and_the_papers_presets_refine_nothing(
        labelme_root: Path, tmp_path: Path) -> None:
    data = ["dataset=labelme", f"dataset.root={labelme_root}", "tracker=none", "limit=2"]
    assert run_once(tmp_path / "default", *data).axes["detector"] == "lightpointnet_skip"
    paper = run_once(tmp_path / "paper", *data, "pipeline=paper")
    assert (paper.axes["detector"], paper.axes["refiner"]) == ("lightpointnet", "none")
    assert run_once(tmp_path / "fig9", *data, "experiment=fig9").axes["refiner"] == "none"


@pytest.mark.skipif(not SHIPPED.is_file(), reason="no shipped patch refiner weights")
def test_the_shipped_refiner_is_counted_keyed_and_keeps_nan_points(labelme_root: Path, tmp_path: Path) -> None:
    overrides = ["dataset=labelme", f"dataset.root={labelme_root}", "detector=template_line", "tracker=none"]
    plain = run_once(tmp_path / "plain", *overrides, "refiner=none")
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


def test_training_from_init_starts_at_its_weights_and_refuses_another_network(labelme_root: Path, tmp_path: Path) -> None:
    assert train_on_drawn_edges(labelme_root, tmp_path / "a", "max_steps=2") == 0
    start = read_checkpoint(tmp_path / "a" / "last.pt")["state_dict"]
    # lr=0: the fine-tune's weights are init's (the batch-norm statistics still move)
    assert train_on_drawn_edges(labelme_root, tmp_path / "b", "max_steps=1", "lr=0", f"init={tmp_path / 'a' / 'last.pt'}") == 0
    tuned = read_checkpoint(tmp_path / "b" / "last.pt")["state_dict"]
    for name, value in start.items():
        if not name.endswith(("running_mean", "running_var", "num_batches_tracked")):
            torch.testing.assert_close(tuned[name], value, msg=name)
    with pytest.raises(SystemExit, match=r"init=.*a/last.pt: its network options .*'hidden': 32.* are not this run's .*'hidden': 16"):
        train_on_drawn_edges(labelme_root, tmp_path / "c", "max_steps=1", "hidden=16", f"init={tmp_path / 'a' / 'last.pt'}")
    with pytest.raises(SystemExit, match=r"init=.*missing.pt: checkpoint .*missing.pt does not exist"):
        train_on_drawn_edges(labelme_root, tmp_path / "d", "max_steps=1", f"init={tmp_path / 'missing.pt'}")


@pytest.mark.slow
def test_a_refiner_trained_on_drawn_edges_moves_points_towards_them(labelme_root: Path, tmp_path: Path) -> None:
    torch.manual_seed(0)
    train_on_drawn_edges(labelme_root, tmp_path, "max_steps=150", "epochs=150")
    refiner = build_plugin("refiner", {"name": "patch", "weights": str(tmp_path / "best.pt"),
                                       "points": ["P_w", "P_r1", "P_r2"]})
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


def test_cascade_centres_are_the_detectors_points_where_they_are_near_the_truth() -> None:
    truth = np.zeros((400, 3, 2), np.float32)
    detected = truth + np.array([0.5, -0.5], np.float32)
    detected[:, 1] = [7.0, 0.0]      # P_r1 too far to hold its truth in the patch
    detected[:, 2] = np.nan          # P_r2 missed
    centres = cascade_centres(truth, detected, reach=5.0, jitter=0.25, rng=np.random.default_rng(0))
    assert np.abs(centres[:, 0] - detected[:, 0]).max() <= 0.25
    assert np.abs(centres[:, 0] - detected[:, 0]).std() > 0.05
    for k in (1, 2):
        assert np.abs(centres[:, k]).max() <= 5.0 and np.abs(centres[:, k]).std() > 1.0


def test_training_from_a_detectors_own_points_with_a_context_patch(labelme_root: Path, tmp_path: Path) -> None:
    assert train_on_drawn_edges(labelme_root, tmp_path, "max_steps=1", "cascade=[lightpointnet]", "context=32",
                                "y_weight=0.25") == 0
    meta = read_checkpoint(tmp_path / "best.pt")["meta"]
    assert meta["config"]["context"] == 32 and meta["train"]["options"]["cascade"] == ["lightpointnet"]
    # the detector's points on the training crops are kept, and are its own predictions
    detector = build_plugin("detector", {"name": "lightpointnet"})
    split = load_split({"name": "labelme", "root": str(labelme_root)}, "train")
    kept = np.load(cascade_file(detector.fingerprint(), split.fingerprint))
    np.testing.assert_allclose(kept, detector.predict(split.images), atol=1e-3)
    refiner = build_plugin("refiner", {"name": "patch", "weights": str(tmp_path / "best.pt")})
    assert refiner.net.channels == 6 and refiner.complexity()["macs"] > 0
    with pytest.raises(SystemExit, match="other options"):
        train_on_drawn_edges(labelme_root, tmp_path, "max_steps=2", "cascade=[lightpointnet]", "context=32")


def test_a_cascade_refuses_a_detector_fitted_at_run_time(labelme_root: Path, tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="cascade='template_line': expected detectors that predict as they are built"):
        train_on_drawn_edges(labelme_root, tmp_path, "max_steps=1", "cascade=[template_line]")


@pytest.mark.parametrize(("option", "message"), [
    ("context=20", r"context=20: expected 0 or a multiple of patch \(16\)"),
    ("patch=20", r"patch=20: expected a multiple of 8"),
])
def test_a_patch_or_context_the_network_cannot_take_is_one_line_naming_it(labelme_root: Path, tmp_path: Path,
                                                                          option: str, message: str) -> None:
    with pytest.raises(SystemExit, match=rf"^python -m benchbench.train: {message}$"):
        train_on_drawn_edges(labelme_root, tmp_path, "max_steps=1", option)
    assert not (tmp_path / "last.pt").exists()


@pytest.mark.parametrize("step", [1, 2])
def test_patches_gathered_from_the_crop_are_grid_samples_of_the_normalised_crop(step: int) -> None:
    images = np.random.default_rng(0).integers(0, 256, (2, 64, 80, 3), dtype=np.uint8)
    # inside, on a pixel centre, and across each border (the samples outside are the normalised image's zeros)
    points = torch.tensor([[[40.3, 30.7], [12.0, 20.0], [2.5, 61.2]], [[78.9, 1.1], [-3.0, 30.0], [40.0, 70.0]]])
    net = PatchRefinerNet(patch=16, width=8, hidden=16)
    gathered = net.sample(torch.from_numpy(images), points, step)
    centre = (16 - 1) / 2 * step
    xs = points[..., 0, None] + torch.arange(16) * step - centre
    ys = points[..., 1, None] + torch.arange(16) * step - centre
    # grid_sample's align_corners=False coordinates of the pixel positions
    grid = torch.stack(torch.broadcast_tensors((2 * xs[:, :, None, :] + 1) / 80 - 1, (2 * ys[:, :, :, None] + 1) / 64 - 1), dim=-1)
    expected = torch.nn.functional.grid_sample(torch.from_numpy(to_input(images)), grid.reshape(2, 3 * 16, 16, 2),
                                               mode="bilinear", padding_mode="zeros", align_corners=False)
    expected = expected.reshape(2, 3, 3, 16, 16).transpose(1, 2).reshape(6, 3, 16, 16)
    np.testing.assert_allclose(gathered.numpy(), expected.numpy(), atol=1e-4)
    assert (gathered[[4, 5]] == 0).any() and (gathered[0] != 0).all()


@pytest.mark.parametrize("context", [0, 32])
def test_the_refiner_on_onnx_runtime_gives_the_points_of_pytorch(tmp_path: Path, context: int) -> None:
    torch.manual_seed(1)
    net = PatchRefinerNet(patch=16, width=8, hidden=16, context=context)
    torch.nn.init.normal_(net.offsets.head[-1].weight, std=5.0)
    weights = save_checkpoint(tmp_path / "refiner.pt", net, CheckpointMeta(
        plugin="patch", axis="refiner", network_class="", input_shape=(3, 16, 16),
        config={"patch": 16, "width": 8, "hidden": 16, "context": context}))
    images = np.stack([edge_image(shift) for shift in (-3, 0, 4)])
    points = np.array([[[x + 1.3, 150.0 + k] for x in EDGE_XS] for k in range(3)], np.float32)
    on = {runtime: build_plugin("refiner", {"name": "patch", "weights": str(weights), "runtime": runtime}).refine(images, points)
          for runtime in ("pytorch", "onnxruntime")}
    assert np.abs(on["pytorch"] - points).max() > 0.1
    np.testing.assert_allclose(on["onnxruntime"], on["pytorch"], atol=1e-4)


def test_the_int8_refiner_gives_the_points_of_fp32_and_runs_on_onnx_runtime_only(labelme_root: Path) -> None:
    images = np.stack([edge_image(shift) for shift in (-3, 0, 4, 7)])
    points = np.array([[[x + 2.0, 150.0 + k] for x in EDGE_XS] for k in range(4)], np.float32)
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 4}
    on = {precision: build_plugin("refiner", {"name": "patch", "runtime": "onnxruntime", "precision": precision,
                                              "calibration": calibration}).refine(images, points)
          for precision in ("fp32", "int8")}
    assert np.abs(on["fp32"] - points).max() > 0.1
    assert np.abs(on["int8"] - on["fp32"]).mean() < 0.25
    with pytest.raises(Exception, match="int8 runs on runtime=onnxruntime"):
        build_plugin("refiner", {"name": "patch", "precision": "int8"})


def test_the_refiner_moves_only_the_points_it_is_given_and_rejects_unknown_ones() -> None:
    images = np.stack([edge_image(shift) for shift in (-3, 4)])
    points = np.array([[[x + 2.0, 150.0] for x in EDGE_XS]] * 2, np.float32)
    every = build_plugin("refiner", {"name": "patch", "points": ["P_w", "P_r1", "P_r2"]}).refine(images, points)
    assert build_plugin("refiner", {"name": "patch"}).config.points == ["P_w", "P_r1", "P_r2"]
    rails = build_plugin("refiner", {"name": "patch", "points": ["P_r1"]}).refine(images, points)
    np.testing.assert_array_equal(rails[:, [0, 2]], points[:, [0, 2]])
    np.testing.assert_allclose(rails[:, 1], every[:, 1], atol=1e-5)
    assert np.abs(every - points).max() > 0.1
    # the exported graph refines only those points too, and only theirs are counted
    one = build_plugin("refiner", {"name": "patch", "points": ["P_r1"], "runtime": "onnxruntime"})
    np.testing.assert_allclose(one.refine(images, points), rails, atol=1e-4)
    all_three = build_plugin("refiner", {"name": "patch", "points": ["P_w", "P_r1", "P_r2"]})
    assert all_three.complexity()["macs"] == pytest.approx(3 * one.complexity()["macs"])
    assert one.complexity()["params"] == all_three.complexity()["params"]
    with pytest.raises(Exception, match=r"refiner.points=\['P_x'\]: expected a non-empty list of P_w, P_r1, P_r2"):
        build_plugin("refiner", {"name": "patch", "points": ["P_x"]})
