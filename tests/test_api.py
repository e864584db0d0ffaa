"""The public API: list_plugins, create, load_records and the metric functions, as the README shows them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import benchbench
from benchbench.core.contracts import Corruption, Detector
from benchbench.core.registry import AXES
from support.images import EDGE_XS, edge_image


def test_the_axes_are_the_registry_axes() -> None:
    assert set(benchbench.AXES) == set(AXES)


def test_list_plugins_names_the_installed_ones() -> None:
    assert "lightpointnet" in benchbench.list_plugins("detector")
    assert {"none", "fog", "mixed"} <= set(benchbench.list_plugins("corruption"))
    with pytest.raises(ValueError, match="unknown axis 'detectors'.*detector"):
        benchbench.list_plugins("detectors")


def test_create_builds_a_plugin_with_options_that_predicts() -> None:
    detector = benchbench.create("detector", "lightpointnet", batch_size=2)
    assert isinstance(detector, Detector) and detector.config.batch_size == 2
    image = edge_image()
    points = detector.predict(np.stack([image] * 3))
    assert points.shape == (3, 3, 2) and points.dtype == np.float32 and np.isfinite(points).all()
    fog = benchbench.create("corruption", "fog", severity=5)
    assert isinstance(fog, Corruption) and fog.config.severity == 5
    foggy, _ = fog(image, 5, np.random.default_rng(0))
    assert foggy.shape == image.shape and not np.array_equal(foggy, image)


def test_create_refuses_an_unknown_option() -> None:
    with pytest.raises(Exception, match="no_such_option"):
        benchbench.create("corruption", "fog", no_such_option=1)


def test_load_records_reads_the_reference_results() -> None:
    frame = benchbench.load_records(Path(__file__).resolve().parents[1] / "results" / "records")
    assert len(frame) > 0 and {"key", "status", "detector", "bin_0_1.mean3"} <= set(frame.columns)


def test_the_metric_functions_score_points() -> None:
    truth = np.array([[[x - 0.5, 160.0] for x in EDGE_XS]], dtype=np.float32)
    found = truth + np.array([[[1.0, 0.0], [3.0, 0.0], [30.0, 0.0]]], dtype=np.float32)
    metrics = benchbench.point_metrics(found, truth, mm_per_px=0.78)
    assert metrics["bin_0_1.P_w"] == 1.0 and metrics["bin_1_5.P_r1"] == 1.0 and metrics["bin_gt_20.P_r2"] == 1.0
    assert metrics["bin_0_1.mean3"] == pytest.approx(1 / 3)
    with pytest.raises(AttributeError):
        benchbench.no_such_function  # noqa: B018
