"""Config values are validated before any work: a value out of its range fails the run with one line
naming the key, the value and what is expected, for the runner's options and every plugin's, third-party
ones included; nothing is recorded as ok."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchbench.core.config import build_plugin
from benchbench.core.problems import ConfigError
from benchbench.records.record import RunRecord
from support.inprocess import install_plugins, run_once

SOURCE = """
from dataclasses import dataclass

import numpy as np
from benchbench.core.contracts import Corruption, PluginConfig, Tracker, TrackStep
from benchbench.core.ranges import found, positive

BRIGHTER = [10, 20, 30, 40, 50]


class Tabled(Corruption):
    # no check of its own: indexes its table by severity (severity 9 would be an IndexError)
    def __call__(self, image, severity, rng, keypoints=None):
        return np.clip(image.astype(int) + BRIGHTER[severity - 1], 0, 255).astype(np.uint8), keypoints


@dataclass
class GainConfig(PluginConfig):
    gain: float = 1.0

    def check(self):
        return [*super().check(), *found(positive("gain", self.gain))]


class Gain(Tracker):
    Config = GainConfig

    def reset(self, calibration):
        pass

    def update(self, points, t):
        return TrackStep(points=points * self.config.gain, verdict="accepted")
"""

ENTRY_POINTS = {"benchbench.corruptions": {"tabled": "Tabled"}, "benchbench.trackers": {"gain": "Gain"}}


@pytest.fixture
def third_party(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A corruption without a severity check and a tracker declaring its own range, as a third-party distribution."""
    install_plugins(tmp_path, monkeypatch, "ranged_plugins", SOURCE, ENTRY_POINTS, distribution="ranged-plugins")


def labelme_run(out: Path, root: Path, *overrides: str) -> RunRecord:
    """One run on the hand-built LabelMe test split."""
    return run_once(out, "dataset=labelme", f"dataset.root={root}", "dataset.split=test", "detector=template_line",
                    *overrides)


def assert_refused(record: RunRecord, out: Path, message: str) -> None:
    """The run failed with exactly this one-line message, built no stage, and no record on disk claims ok."""
    assert record.status == "failed"
    assert record.error == f"ConfigError: {message}"
    assert record.fingerprints == {}  # stopped before any plugin was built (no data read or generated)
    assert "predictions" not in record.artifacts
    assert all(json.loads(p.read_text())["status"] != "ok" for p in (out / "records").glob("*.json"))


@pytest.mark.parametrize("overrides, message", [
    (["corruption=fog", "corruption.severity=7"], "corruption.severity=7: expected an integer in 1..5"),
    (["corruption=gaussian_noise", "corruption.severity=0"], "corruption.severity=0: expected an integer in 1..5"),
    (["limit=-1"], "limit=-1: expected an integer >= 1"),
    (["batch_size=0"], "batch_size=0: expected an integer in 1..4096"),
    (["seed=-3"], "seed=-3: expected an integer >= 0"),
    (["speed.repeats=0"], "speed.repeats=0: expected an integer >= 1"),
    (["dataset.mm_per_px=0"], "dataset.mm_per_px=0.0: expected a finite number > 0"),
    (["tracker.th1_mm=-2"], "tracker.th1_mm=-2.0: expected a finite number > 0"),
    (["tracker=kalman", "tracker.th0_mm=4"], "tracker.th0_mm=4.0: expected a number >= th1_mm (5.0)"),
    (["tracker=kalman", "tracker.meas_sigma_mm=0"], "tracker.meas_sigma_mm=0.0: expected a finite number > 0"),
    (["roi.calibration_frames=0"], "roi.calibration_frames=0: expected an integer >= 1"),
])
def test_a_value_out_of_range_fails_the_run_in_one_line(overrides: list[str], message: str, labelme_root: Path,
                                                        tmp_path: Path) -> None:
    out = tmp_path / "results"
    assert_refused(labelme_run(out, labelme_root, *overrides), out, message)


def test_every_problem_is_named_in_the_one_line(labelme_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    record = labelme_run(out, labelme_root, "batch_size=0", "corruption=fog", "corruption.severity=9")
    assert_refused(record, out, "batch_size=0: expected an integer in 1..4096; corruption.severity=9: expected an integer in 1..5")


def test_an_unknown_split_of_the_synthetic_stills_is_refused_before_generating(tmp_path: Path) -> None:
    out = tmp_path / "results"
    record = run_once(out, "dataset=synthetic_stills", "dataset.split=tset", f"dataset.cache_dir={tmp_path / 'cache'}")
    assert_refused(record, out, "dataset.split='tset': expected one of 'train', 'val', 'test'")
    assert not (tmp_path / "cache").exists()


def test_the_core_checks_the_severity_of_a_third_party_corruption(third_party: None, labelme_root: Path,
                                                                  tmp_path: Path) -> None:
    out = tmp_path / "results"
    record = labelme_run(out, labelme_root, "corruption=tabled", "corruption.severity=9")
    assert_refused(record, out, "corruption.severity=9: expected an integer in 1..5")
    assert labelme_run(out, labelme_root, "corruption=tabled", "corruption.severity=5").status == "ok"


def test_a_third_party_config_declares_its_own_ranges(third_party: None, labelme_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    assert_refused(labelme_run(out, labelme_root, "tracker=gain", "tracker.gain=-1"), out,
                   "tracker.gain=-1.0: expected a finite number > 0")
    with pytest.raises(ConfigError, match=r"^tracker\.gain=0\.0: expected a finite number > 0$"):
        build_plugin("tracker", {"name": "gain", "gain": 0.0})


def test_an_integer_too_large_for_a_float_is_out_of_range() -> None:
    from benchbench.core.ranges import between, positive

    assert "expected a finite number > 0" in str(positive("mm_per_px", 10**400))
    assert "expected an integer in 1..5" in str(between("corruption.severity", 10**400, 1, 5, integer=True))
