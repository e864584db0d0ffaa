"""Detector training (benchbench.training): targets, schedule, freezing, checkpoints with metadata, resume, and a
short training run on real synthetic stills that lowers the validation error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from benchbench.core.registry import get_plugin_class
from benchbench.nn.checkpoints import CheckpointMeta, checkpoint_meta, load_into, read_checkpoint, save_checkpoint
from benchbench.core.keypoints import cell_to_pixel, pixel_to_cell
from benchbench.nn.blazepose import BlazePose
from benchbench.nn.lightpointnet import LightPointNet
from benchbench.training.batches import as_batch
from benchbench.training.detector import detector_config, train
from benchbench.training.objectives import IntegralObjective, LossOptions, TwoBranchObjective, gaussian_targets, set_trainable
from benchbench.training.profiles import PROFILES
from benchbench.training.schedule import StepDecay
from benchbench.training.splits import load_split

BUDGET, FULL, PAPER = PROFILES["budget"], PROFILES["full"], PROFILES["paper"]


def decay(profile) -> StepDecay:
    """A profile's schedule."""
    return StepDecay(profile.lr, profile.gamma, tuple(profile.milestones))


def test_gaussian_targets_peak_at_the_points_cell() -> None:
    rng = np.random.default_rng(1)
    points = torch.from_numpy(rng.uniform(0, 255, size=(4, 3, 2)).astype(np.float32))
    targets = gaussian_targets(points, 64, sigma=2.0)
    assert targets.shape == (4, 3, 64, 64)
    flat = targets.reshape(4, 3, -1).argmax(-1)
    peak = torch.stack([flat % 64, flat // 64], dim=-1).numpy()
    np.testing.assert_array_equal(peak, np.round(pixel_to_cell(points.numpy())))
    # σ = 2 cells: one cell off the exact centre the target is exp(-1/8) of its peak value.
    exact = torch.from_numpy(np.asarray(cell_to_pixel(np.full((1, 3, 2), 20.0)), dtype=np.float32))
    one = gaussian_targets(exact, 64, sigma=2.0)[0, 0]
    assert one[20, 20] == pytest.approx(1.0) and one[20, 21] == pytest.approx(np.exp(-1 / 8), rel=1e-5)


def test_milestones_scale_the_papers_schedule() -> None:
    assert decay(PAPER).milestone_epochs(100) == [30, 60, 90]
    assert decay(PAPER).milestone_epochs(20) == [6, 12, 18]
    assert decay(FULL).milestone_epochs(10) == [5, 8]
    assert [decay(FULL).at_epoch(e, 10) for e in (0, 4, 5, 7, 8, 9)] == pytest.approx([1e-3] * 2 + [1e-4] * 2 + [1e-5] * 2)


class FixedHeatmaps(torch.nn.Module):
    """A 'network' whose heatmap logits are a parameter, decoded by LightPointNet's soft-argmax."""

    def __init__(self, logits: torch.Tensor) -> None:
        super().__init__()
        self.logits = torch.nn.Parameter(logits)
        self.decode = LightPointNet().decode

    def heatmaps(self, x: torch.Tensor) -> torch.Tensor:
        return self.logits

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decode(self.logits)


def test_heatmap_regulariser_vanishes_at_the_gaussian_target_and_grows_away_from_it() -> None:
    points = torch.tensor([[[100.3, 120.7], [40.0, 200.2], [210.9, 64.4]]])
    options = LossOptions(sigma=2.0, heatmap_weight=1.0)
    at_target = FixedHeatmaps(torch.log(gaussian_targets(points, 64, 2.0).clamp_min(1e-30)))
    x = torch.zeros(1, 3, 256, 256)
    plain = IntegralObjective(LossOptions(sigma=2.0, heatmap_weight=0.0)).loss(at_target, x, points)
    assert plain.item() < 0.05 / 256  # the Gaussian's centre of mass is the point itself
    assert IntegralObjective(options).loss(at_target, x, points).item() == pytest.approx(plain.item(), abs=1e-4)
    shifted = FixedHeatmaps(torch.log(gaussian_targets(points + 12.0, 64, 2.0).clamp_min(1e-30)))
    far = IntegralObjective(options).loss(shifted, x, points)
    assert far.item() > 1.0  # 3 cells off on each axis at σ = 2 cells: KL = 2 · 3²/(2·2²) ≈ 2.25 nats
    far.backward()
    assert shifted.logits.grad.abs().sum() > 0


def test_budget_rate_drops_at_fractions_of_the_time() -> None:
    assert [decay(BUDGET).at_fraction(f) for f in (0.0, 0.49, 0.5, 0.79, 0.8, 1.0)] == pytest.approx(
        [1e-3, 1e-3, 1e-4, 1e-4, 1e-5, 1e-5])


@pytest.mark.slow
def test_a_time_budget_ends_training_before_its_epochs(tmp_path: Path) -> None:
    overrides = ["detector=lightpointnet", "profile=budget", "profile.max_minutes=0.05", "profile.batch_size=4",
                 "augment.entries=[]", f"out={tmp_path / 'run'}", "dataset.n_scenes=4",
                 f"dataset.cache_dir={tmp_path / 'data'}", "workers=0"]
    best = train(detector_config(overrides))
    state = read_checkpoint(tmp_path / "run" / "last.pt")["train_state"]
    assert 1 <= state["epoch"] == len(state["history"]) < 20
    assert state["spent"]["integral"] >= 0.05 * 60
    assert best.is_file()
    train(detector_config(overrides))  # the same budget again: spent, so nothing trains
    assert read_checkpoint(tmp_path / "run" / "last.pt")["train_state"]["step"] == state["step"]
    train(detector_config([*overrides, "profile.max_minutes=0.07"]))  # a larger budget trains on
    again = read_checkpoint(tmp_path / "run" / "last.pt")["train_state"]
    assert again["step"] > state["step"] and again["history"][: len(state["history"])] == state["history"]


def test_blazepose_second_stage_freezes_the_heatmap_branch() -> None:
    torch.manual_seed(0)
    net = BlazePose()
    heatmap_stage, regression_stage = TwoBranchObjective(LossOptions(sigma=2.0, heatmap_weight=1.0)).stages(FULL)
    trained = set_trainable(net, regression_stage)
    heatmap_params = [p for m in net.heatmap_branch() for p in m.parameters()]
    assert not any(p.requires_grad for p in heatmap_params)
    assert all(not m.training for m in net.backbone.modules())  # BN statistics frozen too
    assert {id(p) for p in trained} == {id(p) for m in net.regression_branch() for p in m.parameters()}
    before = [p.detach().clone() for p in heatmap_params]
    optimizer = torch.optim.Adam(trained, lr=1e-3)
    x, keypoints = torch.randn(2, 3, 64, 64), torch.full((2, 3, 2), 30.0)
    regression_stage.loss(net, x, keypoints).backward()
    optimizer.step()
    assert all(torch.equal(a, b) for a, b in zip(before, heatmap_params))
    assert regression_stage.predict is not heatmap_stage.predict


def test_checkpoint_round_trip_in_fp16_keeps_metadata_and_points(tmp_path: Path) -> None:
    torch.manual_seed(0)
    net = LightPointNet().eval()
    meta = CheckpointMeta(plugin="lightpointnet", network_class="", input_shape=(3, 256, 256),
                          data_fingerprint="abc", epochs=7, val_metrics={"err_px_mean.mean3": 1.25})
    path = save_checkpoint(tmp_path / "w.pt", net, meta, half=True)
    stored = read_checkpoint(path)
    assert all(v.dtype == torch.float16 for v in stored["state_dict"].values() if v.is_floating_point())
    assert checkpoint_meta(stored).network_class == "benchbench.nn.lightpointnet.LightPointNet"
    other = LightPointNet().eval()
    loaded = load_into(other, path, (3, 256, 256))
    assert (loaded.epochs, loaded.data_fingerprint, loaded.storage_dtype) == (7, "abc", "float16")
    x = torch.randn(1, 3, 256, 256)
    with torch.inference_mode():
        assert torch.allclose(net(x), other(x), atol=0.5)


@pytest.mark.slow
def test_quick_training_on_synthetic_stills_lowers_validation_error_and_resumes(tmp_path: Path) -> None:
    overrides = ["detector=lightpointnet", "profile=quick", f"out={tmp_path}", "augment.entries=[]",
                 "profile.epochs=4", "profile.milestones=[]", "profile.train_limit=96", "profile.val_limit=32"]
    best = train(detector_config(overrides + ["profile.epochs=2"]))
    first = read_checkpoint(tmp_path / "last.pt")["train_state"]
    assert first["epoch"] == 2
    # A second call with more epochs resumes from last.pt instead of starting over.
    train(detector_config(overrides))
    state = read_checkpoint(tmp_path / "last.pt")["train_state"]
    history = state["history"]
    assert [h["epoch"] for h in history] == [1, 2, 3, 4]
    assert history[:2] == first["history"]
    errors = [h["val"]["err_px_mean.mean3"] for h in history]
    print("validation x-error per epoch:", [round(e, 2) for e in errors])
    assert min(errors[1:]) < errors[0]
    meta = checkpoint_meta(read_checkpoint(best))
    assert meta.val_metrics["err_px_mean.mean3"] == min(errors)
    assert meta.data_fingerprint and meta.train["config"]["profile"]["train_limit"] == 96


SHIPPED_LPN = get_plugin_class("detector", "lightpointnet").shipped_weights


@pytest.mark.slow
@pytest.mark.skipif(not SHIPPED_LPN.is_file(), reason="no shipped LightPointNet weights")
def test_init_starts_from_a_checkpoint_and_refuses_another_network(tmp_path: Path) -> None:
    overrides = ["profile=quick", "profile.max_steps=2", "profile.batch_size=2", "profile.lr=0", "augment.entries=[]",
                 "dataset.n_scenes=2", f"dataset.cache_dir={tmp_path / 'data'}", "workers=0", f"init={SHIPPED_LPN}"]
    best = train(detector_config(["detector=lightpointnet", f"out={tmp_path / 'lpn'}", *overrides]))
    shipped = read_checkpoint(SHIPPED_LPN)["state_dict"]
    trained = read_checkpoint(best)["state_dict"]
    net = LightPointNet()
    names = [name for name, _ in net.named_parameters()]
    # lr = 0: the parameters are still the shipped ones (BN statistics move in train mode, weights do not).
    assert all(torch.equal(trained[n].float(), shipped[n].float()) for n in names)
    with pytest.raises(SystemExit, match=r"init=.*LightPointNet.*ReceptionNet"):
        train(detector_config(["detector=receptionnet", f"out={tmp_path / 'rn'}", *overrides]))


@pytest.mark.slow
@pytest.mark.parametrize("detector", ["poseresnet", "blazepose"])
def test_heatmap_networks_form_peaks_at_the_points_within_a_few_hundred_steps(detector: str, tmp_path: Path) -> None:
    """The heatmap objective gives peaks early: after 240 steps on 16 real crops most peaks sit within 2 cells."""
    overrides = [f"detector={detector}", "profile=quick", "profile.epochs=60", "profile.stage2_epochs=0",
                 "profile.max_steps=240", "profile.train_limit=16", "profile.val_limit=4", "profile.batch_size=4",
                 "profile.milestones=[0.9]", "augment.entries=[]", f"out={tmp_path / 'run'}", "dataset.n_scenes=8",
                 f"dataset.cache_dir={tmp_path / 'data'}", "workers=0"]
    config = detector_config(overrides)
    train(config)
    cls = get_plugin_class("detector", detector)
    net = cls.build_network(cls.Config(name=detector))
    load_into(net, tmp_path / "run" / "last.pt", (3, 256, 256))
    split = load_split({"name": "synthetic_stills", "n_scenes": 8, "cache_dir": str(tmp_path / "data")}, "train", 16)
    with torch.inference_mode():
        maps = net.eval().heatmaps(as_batch(split.images, channels_last=False)).float()
    flat = maps.reshape(*maps.shape[:2], -1).argmax(-1)
    peaks = torch.stack([flat % 64, flat // 64], dim=-1).numpy()
    off = np.abs(peaks - pixel_to_cell(split.keypoints)).max(axis=-1)
    print(f"{detector}: {np.mean(off <= 2):.0%} of peaks within 2 cells, median {np.median(off):.1f} cells")
    assert np.mean(off <= 2) >= 0.75
