"""Speed of the trackers: time per frame update over a planted 900-frame sequence (budget 50 µs)."""

from __future__ import annotations

import numpy as np
import pytest

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Calibration

from support.planted_trajectories import plant  # noqa: E402

BUDGET_US = 50.0


@pytest.mark.parametrize("name", ["none", "rule_engine", "kalman"])
def test_tracker_update_per_frame(benchmark, name: str) -> None:
    planted = plant(seed=0)
    detections = planted.detection.astype(np.float32)  # rows are (3, 2) float32 views, as the runner passes them
    times = planted.times.tolist()
    tracker = build_plugin("tracker", {"name": name})
    calibration = Calibration(mm_per_px=planted.mm_per_px, fps=planted.fps)

    def sequence() -> None:
        tracker.reset(calibration)
        for points, t in zip(detections, times):
            tracker.update(points, t)

    benchmark(sequence)
    per_frame_us = benchmark.stats.stats.median / len(times) * 1e6
    print(f"{name}: {per_frame_us:.1f} µs per frame update (median), {per_frame_us / BUDGET_US:.2f} of the {BUDGET_US:.0f} µs budget")
