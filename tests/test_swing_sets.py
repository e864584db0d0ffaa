"""Swing sets and the displacement metrics of stills: one scene, only the wheel moved; disp_gain on stills."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from support.venvs import run_benchbench

from benchbench.core.config import build_plugin
from benchbench.core.frames import points_to_columns
from benchbench.core.keypoints import displacement_mm
from benchbench.metrics.stills import stills_metrics

SHIFTS = 4
N_SCENES = 6


@pytest.fixture(scope="module")
def swing(tmp_path_factory: pytest.TempPathFactory) -> list:
    cache = tmp_path_factory.mktemp("cache")
    config = {"name": "synthetic_stills", "n_scenes": N_SCENES, "split": "test", "swing_shifts": SHIFTS,
              "cache_dir": str(cache), "workers": 1}
    return list(build_plugin("dataset", config))


def test_a_swing_set_moves_the_wheel_and_nothing_else(swing: list) -> None:
    groups: dict[str, list] = {}
    for sample in swing:
        groups.setdefault(sample.meta.group, []).append(sample)
    assert len(groups) >= 1 and all(len(g) == SHIFTS for g in groups.values())
    assert len(swing) == len(groups) * SHIFTS
    for samples in groups.values():
        points = np.stack([s.keypoints for s in samples])
        # the rail edges stay where they are; the flange tip moves, monotonically with the clearance
        np.testing.assert_allclose(points[:, 1:], points[:1, 1:].repeat(SHIFTS, 0), atol=1e-4)
        clearance = np.array([s.meta.extra["clearance_mm"] for s in samples])
        d = np.array([displacement_mm(s.keypoints, s.meta.mm_per_px) for s in samples])
        assert np.all(np.diff(clearance) > 0)
        # D = x_w − x_r1 falls by the clearance gained, up to the perspective of a few per cent
        np.testing.assert_allclose(d - d[0], -(clearance - clearance[0]), rtol=0.06, atol=0.05)
        images = np.stack([s.image for s in samples]).astype(np.int16)
        changed = np.abs(images[1:] - images[:1]).max(axis=-1) > 2
        assert changed.any(axis=(1, 2)).all()
        assert changed.mean() < 0.35  # the wheel moved, not the scene
        # every point stays inside the one box of the set
        assert (points >= 0).all() and (points <= 255).all()


@pytest.fixture(scope="module")
def riding(tmp_path_factory: pytest.TempPathFactory) -> list:
    cache = tmp_path_factory.mktemp("cache")
    config = {"name": "synthetic_stills", "n_scenes": N_SCENES, "split": "test", "swing_shifts": SHIFTS,
              "swing_camera": "wheel", "cache_dir": str(cache), "workers": 1}
    return list(build_plugin("dataset", config))


def test_a_camera_riding_with_the_wheel_moves_the_rail_instead(swing: list, riding: list) -> None:
    assert [s.meta.group for s in riding] == [s.meta.group for s in swing]
    for k in range(0, len(swing), SHIFTS):
        still, ride = swing[k:k + SHIFTS], riding[k:k + SHIFTS]
        points = np.stack([s.keypoints for s in ride])
        # the flange tip stays where it is in the picture; both rail edges move together
        np.testing.assert_allclose(points[:, 0], points[:1, 0].repeat(SHIFTS, 0), atol=0.05)
        moved = points[:, 1:, 0] - points[:1, 1:, 0]
        assert np.all(np.abs(np.diff(moved[:, 0])) > 0.5)
        np.testing.assert_allclose(moved[:, 0], moved[:, 1], rtol=0.1, atol=0.3)
        # the same D, shift by shift, as with the camera fixed to the rail
        d = [displacement_mm(s.keypoints, s.meta.mm_per_px) for s in ride]
        np.testing.assert_allclose(d, [displacement_mm(s.keypoints, s.meta.mm_per_px) for s in still], atol=0.05)
        images = np.stack([s.image for s in ride]).astype(np.int16)
        # the rail and the track bed move under the camera: far more of the picture changes than the flange
        assert (np.abs(images[-1] - images[0]).max(axis=-1) > 2).mean() > 0.35


def test_a_running_train_scrolls_the_bed_and_keeps_the_truth(swing: list, tmp_path: Path) -> None:
    config = {"name": "synthetic_stills", "n_scenes": N_SCENES, "split": "test", "swing_shifts": SHIFTS,
              "swing_track_mm": 137.0, "cache_dir": str(tmp_path), "workers": 1}
    running = list(build_plugin("dataset", config))
    np.testing.assert_array_equal(np.stack([s.keypoints for s in running]), np.stack([s.keypoints for s in swing]))
    assert [s.meta.extra["track_mm"] for s in running[:SHIFTS]] == [137.0 * k for k in range(SHIFTS)]
    first, last = (np.stack([s.image for s in running[k::SHIFTS]]).astype(np.int16) for k in (0, SHIFTS - 1))
    still = np.stack([s.image for s in swing[SHIFTS - 1::SHIFTS]]).astype(np.int16)
    # the first position is the plain set's; the bed under the last one has moved on
    np.testing.assert_array_equal(first, np.stack([s.image for s in swing[::SHIFTS]]))
    moved = (np.abs(last - first).max(axis=-1) > 2).mean()
    assert moved > (np.abs(still - first).max(axis=-1) > 2).mean() + 0.1


def test_an_unknown_swing_camera_is_refused_by_name() -> None:
    with pytest.raises(Exception, match="swing_camera"):
        build_plugin("dataset", {"name": "synthetic_stills", "swing_shifts": SHIFTS, "swing_camera": "bogie"})
    with pytest.raises(Exception, match="swing_track_mm"):
        build_plugin("dataset", {"name": "synthetic_stills", "swing_shifts": SHIFTS, "swing_track_mm": -1.0})


def planted_frames(gain: float) -> pd.DataFrame:
    """Stills of three swing groups whose detected D follows `gain` of the true swing, plus an offset."""
    rng = np.random.default_rng(5)
    rows = []
    for g in range(3):
        base = rng.uniform(-35, -20)
        for k in range(5):
            truth = np.array([[100.0 + base + 2 * k, 120.0], [100.0, 120.0], [180.0, 120.0]])
            found = truth.copy()
            found[0, 0] = 100.0 + base + 4.0 + gain * 2 * k
            rows.append({"group": f"scene{g}", "mm_per_px": 1.0, **points_to_columns("gt", truth),
                         **points_to_columns("raw", found), **points_to_columns("pred", found)})
    return pd.DataFrame(rows)


@pytest.mark.parametrize("gain", [0.5, 1.0])
def test_stills_gain_is_the_slope_within_swing_groups(gain: float) -> None:
    metrics = stills_metrics(planted_frames(gain))
    assert metrics["disp_gain.raw"] == pytest.approx(gain, abs=1e-9)
    assert metrics["disp_gain"] == pytest.approx(gain, abs=1e-9)
    assert metrics["disp_bias_mm.raw"] == pytest.approx(4.0 + (gain - 1.0) * 4.0, abs=1e-9)
    assert metrics["disp_rmse_mm.raw"] >= abs(metrics["disp_bias_mm.raw"])


def test_ungrouped_stills_are_centred_together() -> None:
    frames = planted_frames(0.5).drop(columns="group")
    # without groups the scenes' different bases count as swing that the detector follows in full
    metrics = stills_metrics(frames)
    assert 0.5 < metrics["disp_gain.raw"] < 1.0
    assert "disp_drmse_mm.raw" not in metrics


def test_the_delta_d_error_of_swing_sets_leaves_out_each_sets_offset() -> None:
    frames = planted_frames(1.0)
    # a different steady offset per set, and one frame 3 mm off
    frames["raw_P_w_x"] += frames["group"].map({"scene0": 0.0, "scene1": 5.0, "scene2": -7.0})
    frames.loc[7, "raw_P_w_x"] += 3.0
    metrics = stills_metrics(frames)
    errors = np.zeros(len(frames))
    errors[5:10] = [-0.6, -0.6, 2.4, -0.6, -0.6]  # the jump less its set's mean
    assert metrics["disp_drmse_mm.raw"] == pytest.approx(np.sqrt(np.mean(errors ** 2)), abs=1e-9)
    assert metrics["disp_rmse_mm.raw"] > 4 * metrics["disp_drmse_mm.raw"]


def test_a_run_on_swing_sets_records_the_gain(tmp_path: Path) -> None:
    out = tmp_path / "results"
    result = run_benchbench(
        Path(sys.executable), "dataset=synthetic_stills", f"dataset.n_scenes={N_SCENES}", f"dataset.swing_shifts={SHIFTS}",
        f"dataset.cache_dir={tmp_path / 'cache'}", "detector=template_line", "tracker=none", "speed.enabled=false",
        f"output.dir={out}", cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert "disp_gain.raw" in result.stdout
    (path,) = (out / "records").glob("*.json")
    metrics = json.loads(path.read_text())["metrics"]
    for name in ("disp_gain.raw", "disp_rmse_mm.raw", "disp_bias_mm.raw", "bin_0_1.mean3"):
        assert np.isfinite(metrics[name]), name
