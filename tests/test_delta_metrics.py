"""ΔD metrics: the error of D's change (disp_drmse_mm) and the gain's 95% interval, on planted trajectories."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchbench.core.config import build_plugin
from benchbench.metrics.delta import centred_rmse, slope_half_width, t_quantile_975
from benchbench.metrics.sequence import TAB4_DELTA_COLUMNS, implausibility_table, sequence_metrics
from benchbench.records.record import RunRecord
from benchbench.run.summary import format_summary
from support.planted_trajectories import MM_PER_PX, frames_table, plant


def detected(seed: int, gain: float, bias_mm: float, noise_mm: float, n: int = 600, swing: float = 1.0,
             sequence: str = "s") -> tuple[pd.DataFrame, np.ndarray]:
    """A runner-shaped table whose detected D is gain · D_true + bias + white noise (mm); and D_true in mm.

    `swing` scales the planted ±5 mm hunting of D about its mean.
    """
    planted = plant(n=n, seed=seed, jitter_px=0.0, outlier_rate=0.0, bursts=0)
    rail = planted.truth[:, 1, 0]
    true_d = planted.truth[:, 0, 0] - rail
    true_d = true_d.mean() + swing * (true_d - true_d.mean())
    planted.truth[:, 0, 0] = rail + true_d
    noise = np.random.default_rng(seed + 100).normal(0.0, noise_mm, n)
    planted.detection = planted.truth.copy()
    planted.detection[:, 0, 0] = rail + gain * true_d + (bias_mm + noise) / MM_PER_PX
    return frames_table(planted, build_plugin("tracker", {"name": "none"}), sequence), true_d * MM_PER_PX


def test_drmse_is_the_error_less_its_bias():
    frames, true_mm = detected(seed=1, gain=0.7, bias_mm=3.0, noise_mm=0.5)
    metrics = sequence_metrics(frames)
    expected = np.sqrt((1 - 0.7) ** 2 * np.var(true_mm) + 0.5**2)
    assert metrics["disp_drmse_mm.raw"] == pytest.approx(expected, rel=0.05)
    assert metrics["disp_drmse_mm"] == pytest.approx(metrics["disp_drmse_mm.raw"], rel=1e-4)  # tracker none
    # the bias is the rest of the RMSE
    assert metrics["disp_rmse_mm.raw"] ** 2 == pytest.approx(metrics["disp_drmse_mm.raw"] ** 2 + metrics["disp_bias_mm.raw"] ** 2, rel=1e-6)
    assert metrics["disp_bias_mm.raw"] == pytest.approx(3.0 + (0.7 - 1) * true_mm.mean(), abs=0.1)


def test_pooled_drmse_removes_each_sequence_bias_on_its_own():
    a, _ = detected(seed=2, gain=1.0, bias_mm=-4.0, noise_mm=0.4, n=300, sequence="a")
    b, _ = detected(seed=3, gain=1.0, bias_mm=6.0, noise_mm=0.8, n=100, sequence="b")
    metrics = sequence_metrics(pd.concat([a, b], ignore_index=True))
    assert metrics["disp_drmse_mm.raw@a"] == pytest.approx(0.4, rel=0.12)
    assert metrics["disp_drmse_mm.raw@b"] == pytest.approx(0.8, rel=0.2)
    pooled = np.sqrt((300 * metrics["disp_drmse_mm.raw@a"] ** 2 + 100 * metrics["disp_drmse_mm.raw@b"] ** 2) / 400)
    assert metrics["disp_drmse_mm.raw"] == pytest.approx(pooled, rel=1e-9)
    assert metrics["disp_rmse_mm.raw"] > 3.0  # the biases stay in the RMSE, not in the ΔD error


def test_gain_interval_covers_the_planted_gain_at_its_width():
    frames, true_mm = detected(seed=4, gain=0.8, bias_mm=1.0, noise_mm=1.0)
    metrics = sequence_metrics(frames)
    half = metrics["disp_gain.raw.ci"]
    centred = true_mm - true_mm.mean()
    assert half == pytest.approx(1.96 * 1.0 / np.sqrt(np.sum(centred**2)), rel=0.2)  # white noise: the textbook width
    assert abs(metrics["disp_gain.raw"] - 0.8) < half
    assert half < 0.1


def test_a_sequence_that_hardly_moves_has_a_wide_interval():
    # like Italy_switch: D swings by a few tenths of a mm under mm of frame noise
    frames, true_mm = detected(seed=5, gain=1.0, bias_mm=0.0, noise_mm=1.5, n=50, swing=0.06)
    assert np.std(true_mm) < 0.3
    assert sequence_metrics(frames)["disp_gain.raw.ci"] > 0.5


def ar1(n: int, rho: float, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """(n,) AR(1) noise of stationary standard deviation sigma."""
    noise = np.empty(n)
    noise[0] = rng.normal(0.0, sigma)
    for k in range(1, n):
        noise[k] = rho * noise[k - 1] + rng.normal(0.0, sigma * np.sqrt(1 - rho**2))
    return noise


def test_interval_allows_for_errors_correlated_from_frame_to_frame():
    # a detector's error drifts slowly: 300 frames are far fewer independent samples
    rng = np.random.default_rng(0)
    t = np.arange(300) / 30.0
    inside = []
    for _ in range(60):
        truth = 2.0 * np.sin(2 * np.pi * 0.5 * t + rng.uniform(0, 2 * np.pi))
        found = 0.9 * truth + ar1(len(t), 0.95, 1.0, rng)
        slope = np.sum((truth - truth.mean()) * (found - found.mean())) / np.sum((truth - truth.mean()) ** 2)
        inside.append(abs(slope - 0.9) <= slope_half_width(truth, found, np.zeros(len(t))))
    assert np.mean(inside) >= 0.85


def test_array_functions():
    groups = np.array(["a", "a", "b", "b"])
    assert centred_rmse(np.array([1.0, 3.0, 10.0, np.nan]), groups) == pytest.approx(np.sqrt(2 / 3))
    assert np.isnan(centred_rmse(np.array([np.nan, np.nan]), groups[:2]))
    assert np.isnan(slope_half_width(np.ones(10), np.arange(10.0), np.zeros(10)))  # no swing
    assert t_quantile_975(3) == pytest.approx(3.182, rel=0.01)
    assert t_quantile_975(30) == pytest.approx(2.042, rel=0.002)


def test_tab4_and_the_summary_lead_with_the_delta_error():
    frames, _ = detected(seed=6, gain=0.9, bias_mm=2.0, noise_mm=0.5, sequence="Italy_curve")
    metrics = sequence_metrics(frames)
    table = implausibility_table(metrics)
    assert list(table.columns[1 : 1 + len(TAB4_DELTA_COLUMNS)]) == list(TAB4_DELTA_COLUMNS)
    assert table.loc["Italy_curve", "disp_drmse_mm.raw"] == pytest.approx(metrics["disp_drmse_mm.raw"])
    assert table.loc["Italy_curve", "disp_gain.raw.ci"] == pytest.approx(metrics["disp_gain.raw.ci"])
    summary = format_summary(RunRecord(key="k", status="ok", axes={}, metrics=metrics))
    assert "disp_drmse_mm.raw" in summary and "disp_gain.raw.ci" in summary
    assert f"@Italy_curve  disp_drmse_mm {metrics['disp_drmse_mm@Italy_curve']:.4g}" in summary
