"""Sweeps under Hydra's launchers that run jobs in other processes: joblib (every core) and submitit (SLURM, here local)."""

from __future__ import annotations

import json
import pickle
import sys
from pathlib import Path

import pytest
from hydra.core.utils import JobReturn, JobStatus
from omegaconf import OmegaConf

from support.venvs import run_benchbench

from benchbench.records.record import RunRecord
from benchbench.run.sweep import OUTCOME, SweepProgress, read_outcome

JOBLIB = ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]


def args(root: Path, out: Path) -> list[str]:
    """A run of the classical detector on the six hand-drawn test images."""
    return ["dataset=labelme", f"dataset.root={root}", "dataset.split=test", "detector=template_line",
            f"output.dir={out}", "speed.enabled=false"]


def records(out: Path) -> list[dict]:
    """Every record under an output dir, each parsed as JSON (a torn file fails here)."""
    return [json.loads(p.read_text()) for p in sorted((out / "records").glob("*.json"))]


def outcomes(out: Path) -> list[str]:
    """The statuses the jobs of the sweeps under an output dir left in their folders, sorted."""
    return sorted(json.loads(p.read_text())["status"] for p in (out / "runs").glob(f"*/*/{OUTCOME}"))


def test_the_callback_pickles_into_a_job_whose_outcome_the_launching_copy_counts(tmp_path: Path) -> None:
    sweep_dir = tmp_path / "sweep"
    config = OmegaConf.create({"hydra": {"sweeper": {"params": None}, "overrides": {"task": ["tracker=none,kalman"]},
                                         "sweep": {"dir": str(sweep_dir)}}})
    callback = SweepProgress()
    callback.on_multirun_start(config)
    job = pickle.loads(pickle.dumps(callback))  # what a launcher does with it for each job
    assert job.live is None and job.sweep_id == callback.sweep_id
    for k, status in enumerate(("ok", "failed")):
        record = RunRecord(key=f"k{k}", status=status, axes={"tracker": "none"})
        job_return = JobReturn(status=JobStatus.COMPLETED, _return_value=record)
        job.on_job_end(OmegaConf.create({"hydra": {"runtime": {"output_dir": str(sweep_dir / str(k))}}}), job_return)
    (sweep_dir / "old").mkdir()
    (sweep_dir / "old" / OUTCOME).write_text(json.dumps({"sweep": "an earlier sweep", "status": "failed"}))
    callback.on_multirun_end(config)
    assert callback.counts == {"ok": 1, "failed": 1}
    assert read_outcome(sweep_dir / "old" / OUTCOME, callback.sweep_id) is None


def test_a_joblib_sweep_on_two_workers_records_every_run(labelme_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    result = run_benchbench(Path(sys.executable), *args(labelme_root, out), *JOBLIB, "-m", "tracker=none,rule_engine",
                            cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    done = records(out)
    assert sorted(r["axes"]["tracker"] for r in done) == ["none", "rule_engine"]
    assert all(r["status"] == "ok" for r in done)
    assert outcomes(out) == ["ok", "ok"]
    assert "ok=2" in result.stderr  # the launching process's bar saw both jobs


@pytest.mark.slow
def test_a_failed_run_under_joblib_exits_non_zero(labelme_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    missing = tmp_path / "does_not_exist"
    result = run_benchbench(Path(sys.executable), *args(labelme_root, out), *JOBLIB, "-m",
                            f"dataset.root={labelme_root},{missing}", cwd=tmp_path)
    assert result.returncode == 1, result.stderr
    assert sorted(r["status"] for r in records(out)) == ["failed", "ok"]
    assert outcomes(out) == ["failed", "ok"]


@pytest.mark.slow
def test_two_joblib_jobs_of_one_key_run_it_once(labelme_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    # output options stay out of the key: both jobs are the same run, started together
    result = run_benchbench(Path(sys.executable), *args(labelme_root, out), *JOBLIB, "-m", "output.summary=true,false",
                            cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    [record] = records(out)
    assert record["status"] == "ok"
    assert outcomes(out) == ["ok", "skipped"]


@pytest.mark.slow
def test_a_submitit_local_sweep_records_every_run_and_exits_non_zero_on_a_failure(labelme_root: Path,
                                                                                   tmp_path: Path) -> None:
    out = tmp_path / "results"
    missing = tmp_path / "does_not_exist"
    result = run_benchbench(Path(sys.executable), *args(labelme_root, out), "hydra/launcher=submitit_local", "-m",
                            f"dataset.root={labelme_root},{missing}", cwd=tmp_path)
    assert result.returncode == 1, result.stderr
    assert sorted(r["status"] for r in records(out)) == ["failed", "ok"]
    assert outcomes(out) == ["failed", "ok"]
    assert "failed=1, ok=1" in result.stderr
