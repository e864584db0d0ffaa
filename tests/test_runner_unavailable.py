"""A sweep over detectors some of which have no weights: those are recorded `unavailable` with
the command that trains them, the others run, and the exit status is 0 when nothing failed."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from support.venvs import run_benchbench


def test_a_detector_without_weights_is_unavailable_with_its_training_command(
        labelme_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("BENCHBENCH_CACHE", str(tmp_path / "empty-cache"))  # no trained PoseResNet there
    out = tmp_path / "results"
    result = run_benchbench(Path(sys.executable), "-m", "detector=template_line,poseresnet", "dataset=labelme",
                            f"dataset.root={labelme_root}", "dataset.split=test", "limit=2", "speed.enabled=false",
                            f"output.dir={out}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    records = {r["axes"]["detector"]: r for r in (json.loads(p.read_text()) for p in (out / "records").glob("*.json"))}
    assert records["template_line"]["status"] == "ok"
    assert records["poseresnet"]["status"] == "unavailable"
    assert "python -m benchbench.train detector=poseresnet" in records["poseresnet"]["error"]
