"""Speed of the classical baseline on drawn 256×256 RoIs: stills (whole-RoI search) and a followed sequence."""

from __future__ import annotations

import numpy as np

from benchbench.core.config import build_plugin

from support.drawn_rois import sequence, stills  # noqa: E402


def test_template_line_stills_batch16(benchmark) -> None:
    detector = build_plugin("detector", {"name": "template_line"})
    detector.fit(stills(20, seed=1))
    images = np.stack([s.image for s in stills(16, seed=2)])
    benchmark(detector.predict, images)
    print(f"template_line stills: {16 / benchmark.stats.stats.median:.0f} frames/s")


def test_template_line_sequence_batch16(benchmark) -> None:
    detector = build_plugin("detector", {"name": "template_line"})
    frames = sequence(16, seed=3)
    detector.begin_sequence(frames[:1])
    images = np.stack([s.image for s in frames])
    benchmark(detector.predict, images)
    print(f"template_line sequence: {16 / benchmark.stats.stats.median:.0f} frames/s")
