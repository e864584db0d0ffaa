"""The runner checks what plugins return: misbehaving third-party plugins fail the run with a message
naming the plugin, its distribution and what was wrong; NaN points are counted as misses."""

from __future__ import annotations

from pathlib import Path

import pytest

from support.inprocess import install_plugins, run_once

SOURCE = """
import numpy as np
from benchbench.core.contracts import Corruption, Detector, Tracker, TrackStep

EDGES = np.array([[69.5, 160.0], [119.5, 160.0], [179.5, 160.0]], np.float32)


class Fixed(Detector):
    def predict(self, images):
        return np.tile(EDGES, (len(images), 1, 1))


class OneShort(Fixed):
    def predict(self, images):
        return super().predict(images)[:-1]


class Transposed(Fixed):
    def predict(self, images):
        return super().predict(images).transpose(0, 2, 1)


class Infinite(Fixed):
    def predict(self, images):
        out = super().predict(images)
        out[:, 2, 0] = np.inf
        return out


class NanWheel(Fixed):
    def predict(self, images):
        out = super().predict(images)
        out[:, 0] = np.nan
        return out


class UnitFloat(Corruption):
    def __call__(self, image, severity, rng, keypoints=None):
        return image.astype(np.float32) / 255.0, keypoints


class DropsKeypoints(Corruption):
    def __call__(self, image, severity, rng, keypoints=None):
        return image, keypoints[:2]


class NanKeypoints(Corruption):
    def __call__(self, image, severity, rng, keypoints=None):
        return image, np.full_like(keypoints, np.nan)


class FarKeypoints(Corruption):
    def __call__(self, image, severity, rng, keypoints=None):
        return image, keypoints + 1e6


class OneRuleString(Tracker):
    def reset(self, calibration):
        pass

    def update(self, points, t):
        return TrackStep(points=points, verdict="accepted", fired_rules="rule1")


class Banana(Tracker):
    def reset(self, calibration):
        pass

    def update(self, points, t):
        return TrackStep(points=points, verdict="banana")
"""

ENTRY_POINTS = {
    "benchbench.detectors": {"fixed": "Fixed", "one_short": "OneShort", "transposed": "Transposed",
                             "infinite": "Infinite", "nan_wheel": "NanWheel"},
    "benchbench.corruptions": {"unit_float": "UnitFloat", "drops_keypoints": "DropsKeypoints",
                               "nan_keypoints": "NanKeypoints", "far_keypoints": "FarKeypoints"},
    "benchbench.trackers": {"banana": "Banana", "one_rule_string": "OneRuleString"},
}


@pytest.fixture
def misbehaving(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The misbehaving plugins above, installed as the distribution misbehaving-plugins 0.1.0."""
    install_plugins(tmp_path, monkeypatch, "misbehaving_plugins", SOURCE, ENTRY_POINTS)


def labelme_run(out: Path, root: Path, *overrides: str) -> dict:
    """One run on the hand-built LabelMe test split (6 images of 256×256), the detector's points unrefined."""
    return run_once(out, "dataset=labelme", f"dataset.root={root}", "dataset.split=test", "refiner=none", *overrides)


@pytest.mark.parametrize("overrides, wrong", [
    (["detector=one_short"], "detector 'one_short' (misbehaving-plugins 0.1.0) returned shape (5, 3, 2) for 6 images"),
    (["detector=transposed"], "detector 'transposed' (misbehaving-plugins 0.1.0) returned shape (6, 2, 3) for 6 images"),
    (["detector=infinite"], "detector 'infinite' (misbehaving-plugins 0.1.0) returned infinite points"),
    (["detector=fixed", "corruption=unit_float"],
     "corruption 'unit_float' (misbehaving-plugins 0.1.0) on {image} returned an image as a float32 array of "
     "shape (256, 256, 3); expected a uint8 array"),
    (["detector=fixed", "corruption=drops_keypoints"],
     "corruption 'drops_keypoints' (misbehaving-plugins 0.1.0) on {image} returned keypoints as a float32 array of shape (2, 2)"),
    (["detector=fixed", "corruption=nan_keypoints"],
     "corruption 'nan_keypoints' (misbehaving-plugins 0.1.0) on {image} returned non-finite keypoints for 3 labelled point(s)"),
    (["detector=fixed", "corruption=far_keypoints"],
     "corruption 'far_keypoints' (misbehaving-plugins 0.1.0) on {image} returned keypoints more than one image size "
     "outside the 256×256 image"),
    (["detector=fixed", "tracker=one_rule_string"],
     "tracker 'one_rule_string' (misbehaving-plugins 0.1.0) on {image} returned fired_rules 'rule1'; expected a tuple"),
    (["detector=fixed", "tracker=banana"],
     "tracker 'banana' (misbehaving-plugins 0.1.0) on {image} returned verdict 'banana'; expected one of accepted, corrected, inherited"),
])
def test_a_contract_violation_fails_the_run_naming_plugin_and_distribution(
    misbehaving: None, labelme_root: Path, tmp_path: Path, overrides: list[str], wrong: str
) -> None:
    record = labelme_run(tmp_path / "results", labelme_root, *overrides)
    assert record.status == "failed"
    assert record.error.startswith("ContractViolation: ") and "\n" not in record.error
    assert wrong.format(image=labelme_root / "images" / "test256" / "img_000.png") in record.error, record.error
    assert "predictions" not in record.artifacts


def test_a_plugin_keeping_its_contracts_runs_ok(misbehaving: None, labelme_root: Path, tmp_path: Path) -> None:
    record = labelme_run(tmp_path / "results", labelme_root, "detector=fixed", "tracker=none")
    assert record.status == "ok", record.error
    assert record.metrics["n_frames"] == 6
    assert record.metrics["bin_0_1.mean3"] == pytest.approx(1 / 6)  # one image of six has its edges where Fixed says
    assert record.metrics["n_nan_points"] == 0 and record.metrics["miss_nan_rate"] == 0


def test_nan_points_are_misses_and_counted(misbehaving: None, labelme_root: Path, tmp_path: Path) -> None:
    from benchbench.run.summary import format_summary

    record = labelme_run(tmp_path / "results", labelme_root, "detector=nan_wheel", "tracker=none")
    assert record.status == "ok", record.error
    metrics = record.metrics
    assert metrics["n_nan_points"] == 6 and metrics["n_nan_points.raw"] == 6
    assert metrics["miss_nan_rate"] == pytest.approx(1 / 3)
    assert metrics["bin_gt_20.P_w"] == 1.0 and metrics["bin_gt_20.mean3"] == pytest.approx(1 / 3)
    summary = format_summary(record)
    assert "miss_nan_rate" in summary and "n_nan_points" in summary
