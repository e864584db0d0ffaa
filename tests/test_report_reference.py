"""Fig. 9 where some networks have no weights: the report shows the shipped reference records of
those detectors, marked as such, next to the runs made here."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd
import pytest

from benchbench.report.reference import reference_dir, same_data
from benchbench.records.table import load_records
from support.venvs import run_benchbench

UNSHIPPED = ("poseresnet", "blazepose")


def reference_mean3(detector: str) -> float:
    """bin_0_1.mean3 of the shipped reference record of `detector` on the clean test stills (Fig. 9)."""
    for path in reference_dir().glob("*.json"):
        record = json.loads(path.read_text())
        config = record["config"]
        if (record["axes"]["detector"], record["axes"]["corruption"], record["axes"]["tracker"]) == (detector, "none", "none") \
                and record["axes"]["dataset"] == "synthetic_stills" and not config["dataset"].get("swing_shifts"):
            return record["metrics"]["bin_0_1.mean3"]
    raise AssertionError(f"no reference record of {detector} on the clean test stills")


def test_detectors_without_weights_are_reported_by_their_reference_records(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("BENCHBENCH_CACHE", str(tmp_path / "cache"))  # no trained networks, no data
    out = tmp_path / "results"
    run = run_benchbench(Path(sys.executable), "-m", "experiment=fig9", f"detector={','.join(UNSHIPPED)}", "limit=2",
                         f"output.dir={out}", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    statuses = [json.loads(p.read_text())["status"] for p in (out / "records").glob("*.json")]
    assert statuses == ["unavailable"] * len(UNSHIPPED)
    assert not (tmp_path / "cache" / "synthetic").exists()  # known before any data was generated

    report = run_benchbench(Path(sys.executable), str(out), "--no-figures", cwd=tmp_path, module="benchbench.report")
    assert report.returncode == 0, report.stderr
    table = pd.read_csv(out / "report" / "table.csv")
    assert sorted(table["detector"]) == sorted(UNSHIPPED)
    assert set(table["source"]) == {"reference"}
    for detector in UNSHIPPED:
        row = table[table["detector"] == detector].iloc[0]
        assert row["bin_0_1.mean3"] == pytest.approx(reference_mean3(detector))

    bare = run_benchbench(Path(sys.executable), str(out), "--no-figures", "--no-reference", cwd=tmp_path,
                          module="benchbench.report")
    assert bare.returncode == 2 and "no ok records among 2" in bare.stderr


def test_a_record_from_before_an_option_existed_matches_its_default_only() -> None:
    """Most reference records hold no dataset.wheel_point: they ran on the flange tip, not on the inner face."""
    reference = load_records([reference_dir()])
    stills = reference[(reference["dataset"] == "synthetic_stills") & (reference["status"] == "ok")]
    written = stills["cfg.dataset.wheel_point"] if "cfg.dataset.wheel_point" in stills.columns \
        else pd.Series(None, index=stills.index, dtype=object)
    assert written.isna().any() and set(written.dropna()) <= {"flange_tip"}
    stills = stills[written.isna()]  # the records written before the option existed
    run = stills.iloc[0].copy()
    assert same_data(run, stills).iloc[0]
    run["cfg.dataset.wheel_point"] = "flange_tip"
    assert same_data(run, stills).iloc[0]
    run["cfg.dataset.wheel_point"] = "inner_face"
    assert not same_data(run, stills).any()


@pytest.mark.slow
def test_a_default_run_of_a_detector_without_weights_gets_its_reference_row_under_its_own_tracker(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A default run (tracker=rule_engine) of PoseResNet is unavailable here; the reference benchmark ran it with
    tracker=none, and the report shows that record as what it is."""
    monkeypatch.setenv("BENCHBENCH_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "results"
    run = run_benchbench(Path(sys.executable), "detector=poseresnet", "limit=2", f"output.dir={out}", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    [record] = [json.loads(p.read_text()) for p in (out / "records").glob("*.json")]
    assert (record["status"], record["axes"]["tracker"]) == ("unavailable", "rule_engine")

    report = run_benchbench(Path(sys.executable), str(out), "--no-figures", cwd=tmp_path, module="benchbench.report")
    assert report.returncode == 0, report.stderr
    table = pd.read_csv(out / "report" / "table.csv")
    [row] = table.to_dict("records")
    assert (row["detector"], row["source"]) == ("poseresnet", "reference")
    assert row["tracker"] == "none"  # the tracker it was measured with, not the run's
    assert row["bin_0_1.mean3"] == pytest.approx(reference_mean3("poseresnet"))
