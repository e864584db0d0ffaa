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
    assert 0.5 < stills_metrics(frames)["disp_gain.raw"] < 1.0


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
