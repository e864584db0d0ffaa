"""Sequence metrics: implausibility on the raw detections (Tab. 4), verdict rates, displacement error in mm."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchbench.core.config import build_plugin
from benchbench.core.frames import points_columns
from benchbench.core.plausibility import PlausibilityConfig
from benchbench.metrics.sequence import (
    frame_evaluation,
    implausibility_table,
    plausibility_config,
    read_frames,
    sequence_metrics,
)
from support.planted_trajectories import MM_PER_PX, plant, frames_table


def tracker(name: str):
    """A tracker built through the registry."""
    return build_plugin("tracker", {"name": name})


def still_frames(n: int = 20, sequence: str = "s") -> pd.DataFrame:
    """A runner-shaped table of a still wheel, detected and tracked exactly (no tracker)."""
    planted = plant(n=n, seed=0, jitter_px=0.0, outlier_rate=0.0, bursts=0)
    planted.truth[:] = planted.truth[0]
    planted.detection[:] = planted.truth
    frames = frames_table(planted, tracker("none"), sequence)
    frames[points_columns("pred")] = frames[points_columns("gt")].to_numpy()  # exact, not via float32
    return frames


def test_a_single_outlier_counts_once_under_its_rule():
    frames = still_frames()
    frames.loc[10, "raw_P_w_x"] += 15.0  # ΔD = 11.7 mm: rule 5 (and the frame after is plausible again)
    metrics = sequence_metrics(frames)
    assert metrics["implausible_count"] == 1.0
    assert metrics["implausible_rate"] == pytest.approx(1 / 20)
    assert metrics["implausible_rate.rule5"] == pytest.approx(1 / 20)
    assert all(metrics[f"implausible_rate.rule{k}"] == 0.0 for k in (1, 2, 3, 4))
    assert metrics["implausible_rate@s"] == pytest.approx(1 / 20) and metrics["n_frames@s"] == 20.0


def test_implausibility_does_not_depend_on_the_tracker_and_is_what_the_rule_engine_rejects():
    planted = plant(n=600, seed=5)
    by_tracker = {name: sequence_metrics(frames_table(planted, tracker(name))) for name in ("none", "rule_engine", "kalman")}
    rates = {name: m["implausible_rate"] for name, m in by_tracker.items()}
    assert len(set(rates.values())) == 1 and rates["none"] > 0.02
    assert by_tracker["rule_engine"]["inherited_rate"] == pytest.approx(rates["rule_engine"])
    assert by_tracker["none"]["inherited_rate"] == 0.0 and by_tracker["none"]["corrected_rate"] == 0.0
    per_rule = [by_tracker["none"][f"implausible_rate.rule{k}"] for k in range(1, 6)]
    assert max(per_rule) <= rates["none"] <= sum(per_rule)


def test_displacement_error_of_a_known_offset():
    frames = still_frames()
    frames["pred_P_w_x"] += 2.0  # D off by 2 px = 1.56 mm on every frame
    frames.loc[5, "pred_P_w_x"] += 3.0  # and by 5 px = 3.9 mm on one
    metrics = sequence_metrics(frames)
    expected = np.full(20, 2.0 * MM_PER_PX)
    expected[5] = 5.0 * MM_PER_PX
    assert metrics["disp_rmse_mm"] == pytest.approx(np.sqrt(np.mean(expected**2)))
    assert metrics["disp_max_mm"] == pytest.approx(5.0 * MM_PER_PX)
    assert metrics["disp_rmse_mm.raw"] == pytest.approx(0.0, abs=1e-9)
    assert metrics["disp_bias_mm"] == pytest.approx(np.mean(expected))
    # the one spike is two frame-to-frame steps of 3 px among 19
    assert metrics["disp_jitter_mm"] == pytest.approx(3.0 * MM_PER_PX / np.sqrt(19))


def test_bias_and_jitter_separate_a_constant_offset_from_frame_noise():
    frames = still_frames(n=4000)
    rng = np.random.default_rng(0)
    frames["raw_P_w_x"] += 2.0 + rng.normal(0.0, 1.0, len(frames))  # 2 px bias, 1 px white noise
    metrics = sequence_metrics(frames)
    assert metrics["disp_bias_mm.raw"] == pytest.approx(2.0 * MM_PER_PX, rel=0.03)
    assert metrics["disp_jitter_mm.raw"] == pytest.approx(1.0 * MM_PER_PX, rel=0.05)
    assert metrics["disp_rmse_mm.raw"] ** 2 == pytest.approx(
        metrics["disp_bias_mm.raw"] ** 2 + metrics["disp_jitter_mm.raw"] ** 2, rel=0.05
    )


def test_corner_and_normal_split():
    frames = still_frames()
    frames.loc[8:11, "corner_case"] = "vegetation"
    frames.loc[8:11, "pred_P_r1_x"] -= 4.0
    metrics = sequence_metrics(frames)
    assert metrics["disp_rmse_mm.corner"] == pytest.approx(4.0 * MM_PER_PX)
    assert metrics["disp_rmse_mm.normal"] == pytest.approx(0.0, abs=1e-9)
    assert metrics["disp_max_mm.raw.corner"] == pytest.approx(0.0, abs=1e-9)


def test_the_delta_d_error_outside_corner_cases_is_not_swamped_by_them():
    frames = still_frames(n=40)
    rng = np.random.default_rng(3)
    frames["pred_P_w_x"] += 1.0 + rng.normal(0.0, 0.5, len(frames))  # steady offset and fine noise everywhere
    frames.loc[30:35, "corner_case"] = "vegetation_occlusion"
    frames.loc[30:35, "pred_P_w_x"] += 12.0  # weeds: gross errors on six frames
    metrics = sequence_metrics(frames)
    err = (frames["pred_P_w_x"] - frames["gt_P_w_x"]).to_numpy() * MM_PER_PX
    normal = np.ones(len(frames), dtype=bool)
    normal[30:36] = False
    assert metrics["disp_drmse_mm.normal"] == pytest.approx(np.std(err[normal]))
    assert metrics["disp_drmse_mm.corner"] == pytest.approx(np.std(err[~normal]))
    assert metrics["disp_drmse_mm"] == pytest.approx(np.std(err))
    assert metrics["disp_drmse_mm"] > 5 * metrics["disp_drmse_mm.normal"]
    assert metrics["disp_drmse_mm.raw.normal"] == pytest.approx(0.0, abs=1e-9)
    assert metrics["disp_drmse_mm.normal@s"] == pytest.approx(metrics["disp_drmse_mm.normal"])


def test_unlabelled_frames_give_no_displacement_error_but_implausibility():
    frames = still_frames()
    frames[points_columns("gt")] = np.nan
    metrics = sequence_metrics(frames)
    assert not any(key.startswith("disp_") for key in metrics)
    assert metrics["implausible_rate"] == 0.0


def test_pooled_and_per_sequence_metrics():
    a = frames_table(plant(n=300, seed=1), tracker("rule_engine"), "a")
    b = frames_table(plant(n=100, seed=2), tracker("rule_engine"), "b")
    metrics = sequence_metrics(pd.concat([a, b], ignore_index=True))
    alone = {name: sequence_metrics(table) for name, table in (("a", a), ("b", b))}
    for key in ("implausible_rate", "inherited_rate", "disp_rmse_mm", "disp_max_mm.raw"):
        assert metrics[f"{key}@a"] == pytest.approx(alone["a"][key])
        assert metrics[f"{key}@b"] == pytest.approx(alone["b"][key])
    assert metrics["implausible_rate"] == pytest.approx((300 * alone["a"]["implausible_rate"] + 100 * alone["b"]["implausible_rate"]) / 400)
    assert metrics["disp_max_mm"] == pytest.approx(max(alone["a"]["disp_max_mm"], alone["b"]["disp_max_mm"]))
    assert all(isinstance(v, float) for v in metrics.values())
    table = implausibility_table(metrics)
    assert list(table.index) == ["a", "b"]
    assert table.loc["a", "n_frames"] == 300 and table.loc["b", "implausible_rate"] == pytest.approx(alone["b"]["implausible_rate"])


def test_frames_in_any_row_order():
    frames = frames_table(plant(n=200, seed=3), tracker("none"))
    shuffled = frames.sample(frac=1.0, random_state=0)
    assert sequence_metrics(shuffled) == pytest.approx(sequence_metrics(frames))


def test_thresholds_change_the_rates():
    frames = frames_table(plant(n=300, seed=4), tracker("none"))
    default = sequence_metrics(frames)["implausible_rate"]
    lenient = sequence_metrics(frames, PlausibilityConfig(th1_mm=20.0, th0_mm=40.0, a_ymax_m_s2=100.0))["implausible_rate"]
    assert lenient < default
    assert sequence_metrics(frames, build_plugin("tracker", {"name": "rule_engine"}).config)["implausible_rate"] == default


def test_plausibility_config_from_anything():
    assert plausibility_config(None) == PlausibilityConfig()
    assert plausibility_config({"th0_mm": 12.0}).th0_mm == 12.0
    assert plausibility_config(build_plugin("tracker", {"name": "kalman", "th1_mm": 4.0}).config).th1_mm == 4.0


def test_csv_round_trip(tmp_path):
    frames = frames_table(plant(n=200, seed=6), tracker("rule_engine"))
    path = tmp_path / "predictions.csv"
    frames.to_csv(path, index=False)
    back = read_frames(path)
    assert back["corner_case"].tolist() == frames["corner_case"].tolist()
    assert back["fired_rules"].tolist() == frames["fired_rules"].tolist()
    assert sequence_metrics(back) == pytest.approx(sequence_metrics(frames))


def test_frame_evaluation_columns():
    evaluation = frame_evaluation(frames_table(plant(n=100, seed=7), tracker("kalman")))
    for column in ("D_gt_mm", "D_raw_mm", "D_pred_mm", "err_mm", "err_mm.raw", "corner", "implausible", "implausible.rule5"):
        assert column in evaluation
    assert evaluation["D_gt_mm"].between(10.0, 25.0).all()  # the planted D: 15.6 mm ± 5 mm


def attenuated(seed: int, gain: float, offset_px: float, sequence: str, shift_px: float = 0.0) -> pd.DataFrame:
    """A planted sequence (true wheel point shifted by `shift_px`) whose detected D is `gain` × the true D
    plus an offset; the rail points are detected exactly."""
    planted = plant(n=300, seed=seed, jitter_px=0.0, outlier_rate=0.0, bursts=0)
    planted.truth[:, 0, 0] += shift_px
    planted.detection = planted.truth.copy()
    true_d = planted.truth[:, 0, 0] - planted.truth[:, 1, 0]
    planted.detection[:, 0, 0] = planted.truth[:, 1, 0] + gain * true_d + offset_px
    return frames_table(planted, tracker("none"), sequence)


def test_displacement_gain_measures_an_attenuated_swing_within_each_sequence():
    # two sequences, the same gain, mean displacements and offsets far apart: a slope pooled over
    # both without centring each on its own mean would take the offsets' difference for a swing
    frames = pd.concat([attenuated(1, 0.5, -20.0, "a"), attenuated(2, 0.5, 30.0, "b", shift_px=10.0)],
                       ignore_index=True)
    metrics = sequence_metrics(frames)
    assert metrics["disp_gain.raw"] == pytest.approx(0.5, abs=1e-4)
    assert metrics["disp_gain.raw@a"] == pytest.approx(0.5, abs=1e-4)
    assert metrics["disp_gain"] == pytest.approx(0.5, abs=1e-4)  # tracker none: pred is raw
    assert implausibility_table(metrics)["disp_gain.raw"].tolist() == pytest.approx([0.5, 0.5], abs=1e-4)
    exact = sequence_metrics(attenuated(3, 1.0, 0.0, "c"))
    assert exact["disp_gain.raw"] == pytest.approx(1.0, abs=1e-4)


def test_a_still_wheel_has_no_displacement_gain():
    metrics = sequence_metrics(still_frames())
    assert "disp_gain.raw" not in metrics and "disp_gain" not in metrics
