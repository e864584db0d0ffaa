"""Tracking a finished run's detections again: the same points as a full run with that tracker, the frames included."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchbench.core.frames import frame_points
from benchbench.run.retrack import main
from support.venvs import run_benchbench

SEQUENCE = ["dataset=synthetic_sequences", "dataset.sequence=Italy_switch", "dataset.frames_limit=12",
            "detector=template_line", "refiner=none", "speed.enabled=false"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, dict]]:
    """Run folders and records of one sequence under rule_engine and frame_flow, by tracker."""
    out = tmp_path_factory.mktemp("retrack") / "results"
    result = run_benchbench(Path(sys.executable), *SEQUENCE, f"output.dir={out}", "-m", "tracker=rule_engine,frame_flow",
                            cwd=out.parent)
    assert result.returncode == 0, result.stderr
    records = [json.loads(p.read_text()) for p in (out / "records").glob("*.json")]
    return {r["axes"]["tracker"]: (out / r["artifacts"]["run_dir"], r) for r in records}


def test_retracking_gives_the_points_and_metrics_of_a_full_run_with_that_tracker(runs, tmp_path, capsys):
    rule_dir, _ = runs["rule_engine"]
    flow_dir, flow_record = runs["frame_flow"]
    assert main([str(rule_dir), "tracker=frame_flow", "--out", str(tmp_path)]) == 0
    retracked = pd.read_csv(tmp_path / "predictions.csv")
    full = pd.read_csv(flow_dir / "predictions.csv")
    np.testing.assert_array_equal(frame_points(retracked, "raw"), frame_points(full, "raw"))
    np.testing.assert_allclose(frame_points(retracked, "pred"), frame_points(full, "pred"), atol=1e-4)
    assert retracked["verdict"].tolist() == full["verdict"].tolist()
    assert np.allclose(retracked[[c for c in full.columns if c.startswith("pred_full_")]],
                       full[[c for c in full.columns if c.startswith("pred_full_")]], atol=1e-4)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["disp_drmse_mm"] == pytest.approx(flow_record["metrics"]["disp_drmse_mm"], abs=1e-4)
    printed = capsys.readouterr().out
    assert "tracker frame_flow on the detections of" in printed and "@Italy_switch  disp_drmse_mm" in printed


def test_a_trackers_options_reach_it_and_its_own_tracker_reproduces_the_run(runs, tmp_path):
    rule_dir, _ = runs["rule_engine"]
    assert main([str(rule_dir), "tracker=rule_engine", "--out", str(tmp_path / "same")]) == 0
    same = pd.read_csv(tmp_path / "same" / "predictions.csv")
    np.testing.assert_allclose(frame_points(same, "pred"), frame_points(pd.read_csv(rule_dir / "predictions.csv"), "pred"),
                               atol=1e-5)
    assert main([str(rule_dir), "tracker=kalman", "tracker.meas_sigma_mm=3", "--out", str(tmp_path / "k")]) == 0
    assert main([str(rule_dir), "tracker=kalman"]) == 0
    assert (rule_dir / "retrack_kalman" / "metrics.json").is_file()


def test_bad_run_folders_and_trackers_are_one_line_each(runs, tmp_path, capsys):
    rule_dir, _ = runs["rule_engine"]
    assert main([str(tmp_path), "tracker=kalman"]) == 2
    assert f"{tmp_path / 'predictions.csv'}: not found" in capsys.readouterr().err
    assert main([str(rule_dir), "tracker=kalman", "tracker.meas_sigma_mm=-1"]) == 2
    assert "meas_sigma_mm=-1" in capsys.readouterr().err
    assert main([str(rule_dir), "tracker=nope"]) == 2
    assert "unknown tracker 'nope'" in capsys.readouterr().err
    assert main([str(rule_dir), "detector=lightpointnet"]) == 2
    assert "expected one tracker=NAME" in capsys.readouterr().err
    # frames wanted, but the run's folder lost its config
    (tmp_path / "copy").mkdir()
    (tmp_path / "copy" / "predictions.csv").write_bytes((rule_dir / "predictions.csv").read_bytes())
    assert main([str(tmp_path / "copy"), "tracker=frame_flow"]) == 2
    assert "config.yaml: not found" in capsys.readouterr().err


def test_unreadable_tables_configs_and_options_are_one_line_each_and_a_folder_not_written_loses_nothing(runs, tmp_path,
                                                                                                       capsys):
    rule_dir, _ = runs["rule_engine"]
    broken = tmp_path / "broken"
    (broken / ".hydra").mkdir(parents=True)
    (broken / "predictions.csv").write_text("a,b\n1,2\n")
    assert main([str(broken), "tracker=kalman"]) == 2
    assert "not a run's per-frame table (no column source" in capsys.readouterr().err
    (broken / "predictions.csv").write_bytes((rule_dir / "predictions.csv").read_bytes())
    (broken / ".hydra" / "config.yaml").write_text("x: [\n")
    assert main([str(broken), "tracker=frame_flow"]) == 2
    assert "config.yaml: not a readable config" in capsys.readouterr().err
    assert main([str(rule_dir), "tracker=kalman", "tracker.bogus=1"]) == 2
    assert "tracker 'kalman': Key 'bogus'" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main([str(rule_dir), "tracker=kalman", "--out", str(blocker / "out")]) == 2
    captured = capsys.readouterr()
    assert f"cannot write {blocker / 'out'}" in captured.err and "@Italy_switch  disp_drmse_mm" in captured.out
