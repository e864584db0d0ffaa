"""A run warns where the data labels P_w at another point of the wheel than the detector was trained on."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from support.venvs import run_benchbench

from benchbench.core.config import build_plugin
from benchbench.run.label_check import trained_wheel_point, wheel_point_warning


@pytest.fixture(scope="module")
def detector():
    return build_plugin("detector", {"name": "lightpointnet"})


def _stills(tmp_path: Path, **extra):
    return build_plugin("dataset", {"name": "synthetic_stills", "n_scenes": 2, "cache_dir": str(tmp_path), "workers": 1, **extra})


def test_the_shipped_weights_were_trained_on_the_flange_tip(detector) -> None:
    assert trained_wheel_point(detector) == "flange_tip"


def test_a_run_on_the_inner_face_is_warned_about_and_the_flange_tip_is_not(detector, tmp_path: Path) -> None:
    assert wheel_point_warning(detector, _stills(tmp_path)) is None
    warning = wheel_point_warning(detector, _stills(tmp_path, wheel_point="inner_face"))
    assert "'lightpointnet'" in warning and "flange_tip" in warning and "dataset.wheel_point=inner_face" in warning


def test_a_users_labels_are_not_second_guessed(detector, labelme_root: Path) -> None:
    labelme = build_plugin("dataset", {"name": "labelme", "root": str(labelme_root), "split": "test"})
    assert wheel_point_warning(detector, labelme) is None


def test_the_warning_is_printed_and_recorded(tmp_path: Path) -> None:
    out = tmp_path / "results"
    args = ["dataset.n_scenes=2", "dataset.wheel_point=inner_face", f"dataset.cache_dir={tmp_path / 'cache'}",
            "tracker=none", "speed.repeats=2", f"output.dir={out}"]
    result = run_benchbench(Path(sys.executable), *args, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "warning: detector 'lightpointnet_skip' was trained with P_w on the flange_tip" in result.stdout
    (record,) = [json.loads(p.read_text()) for p in (out / "records").glob("*.json")]
    assert record["status"] == "ok" and record["warnings"] == [next(
        line.split("warning: ", 1)[1] for line in result.stdout.splitlines() if "warning: " in line)]
