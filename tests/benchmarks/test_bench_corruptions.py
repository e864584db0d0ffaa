"""Speed of every corruption on a 256×256 crop (random_crop: cutting one from a 1920×1080 frame).

Bar: median under 2 ms, under 3 ms for fog, snow and frost. Timings are printed and
stored in extra_info, not asserted:

    python -m pytest tests/benchmarks/test_corruptions.py -q -s --benchmark-columns=median,iqr,rounds
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from benchbench.core.config import build_plugin
from benchbench.plots.scene_sketch import sketch_wheel_rail
from benchbench_plugins.corruptions.mixed import PHOTOMETRIC

NAMES = ("none",) + PHOTOMETRIC + ("hflip", "rotation", "perspective", "random_crop", "mixed")
BAR_MS = {"fog": 3.0, "snow": 3.0, "frost": 3.0}


@pytest.fixture(scope="module")
def crop() -> tuple[np.ndarray, np.ndarray]:
    return sketch_wheel_rail(256, seed=0)


@pytest.mark.parametrize("severity", [1, 3, 5])
@pytest.mark.parametrize("name", NAMES)
def test_corruption_speed(benchmark, name, severity, crop):
    image, keypoints = crop
    if name == "random_crop":
        image = cv2.resize(image, (1920, 1080))
        keypoints = keypoints * np.float32([1920 / 256, 1080 / 256])
    corruption = build_plugin("corruption", {"name": name})
    rng = np.random.default_rng(0)
    corruption(image, severity, rng, keypoints)  # builds cached tables and textures
    out, _ = benchmark.pedantic(corruption, args=(image, severity, rng, keypoints), rounds=150, warmup_rounds=10)
    assert out.dtype == np.uint8 and out.shape[:2] == (256, 256)
    median_ms, min_ms = benchmark.stats.stats.median * 1e3, benchmark.stats.stats.min * 1e3
    bar = BAR_MS.get(name, 2.0)
    benchmark.extra_info.update(median_ms=round(median_ms, 3), bar_ms=bar, ratio_to_bar=round(median_ms / bar, 2))
    print(f"\n{name} severity {severity}: median {median_ms:.3f} ms, min {min_ms:.3f} ms "
          f"(bar {bar} ms, median {median_ms / bar:.2f} of it)")
