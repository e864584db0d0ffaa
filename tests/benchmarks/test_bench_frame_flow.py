"""Speed of the trackers that see the frames: time per frame update on drawn 256×256 RoIs, the band registration included."""

from __future__ import annotations

import numpy as np

import pytest

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Calibration

from support.drawn_rois import sequence  # noqa: E402


@pytest.mark.parametrize("name", ["frame_flow", "frame_anchor"])
def test_frame_tracker_update_per_frame(benchmark, name: str) -> None:
    samples = sequence(60, seed=0)
    rng = np.random.default_rng(1)
    detections = [(s.keypoints + rng.normal(0.0, 1.0, s.keypoints.shape)).astype(np.float32) for s in samples]
    tracker = build_plugin("tracker", {"name": name})
    calibration = Calibration(mm_per_px=0.78, fps=30.0)

    def run() -> None:
        tracker.reset(calibration)
        for k, (sample, points) in enumerate(zip(samples, detections)):
            tracker.update(points, k / 30.0, frame=sample.image)

    benchmark(run)
    print(f"{name}: {benchmark.stats.stats.median / len(samples) * 1e3:.2f} ms per frame update (median)")
