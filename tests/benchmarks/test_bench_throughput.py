"""Batch throughput on this machine's CPU cores: LightPointNet at batch 16 (Tab. 5's throughput_fps.b16), in one run.

Printed, as ratios of figures measured here: ONNX Runtime int8 as one session on every core and as
two single-thread instances sharing each batch (`backend.instances=2`), against the bar of 200 FPS
and against the same run's PyTorch eager fp32. Every variant runs its image path on uint8 crops, as
the runner's speed measurement does:

    python -m pytest tests/benchmarks/test_bench_throughput.py -q -s --benchmark-columns=median,min,rounds
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest


from support.image_predictors import Prepared, image_predictors
from support.tiny_detectors import lightpointnet_detector, sketches

BATCH = 16
BAR_FPS = 200.0
REFERENCE = "pytorch fp32"
THREADS = os.cpu_count() or 1
VARIANTS: dict[str, dict[str, object]] = {
    REFERENCE: {"name": "pytorch"},
    "onnxruntime int8": {"name": "onnxruntime", "precision": "int8", "threads": THREADS},
    "onnxruntime int8, 2 instances": {"name": "onnxruntime", "precision": "int8", "threads": THREADS, "instances": 2},
}
RATES: dict[str, float] = {}
"""Images per second of each variant measured in this run (median round)."""


@pytest.fixture(scope="module")
def predictors(tmp_path_factory: pytest.TempPathFactory, labelme_root: Path) -> Prepared:
    """LightPointNet (random weights: speed does not depend on them) on every variant, int8 calibrated on LabelMe crops."""
    folder = tmp_path_factory.mktemp("throughput")
    mp = pytest.MonkeyPatch()
    mp.setenv("BENCHBENCH_CACHE", str(folder / "cache"))
    yield image_predictors(lightpointnet_detector(folder), VARIANTS, labelme_root)
    mp.undo()


@pytest.mark.parametrize("label", list(VARIANTS))
def test_lightpointnet_throughput_batch16(benchmark, label: str, predictors) -> None:
    predict = predictors.get_or_skip(label)
    crops = np.concatenate([sketches(4, seed=s) for s in range(BATCH // 4)])
    points = benchmark.pedantic(predict, args=(crops,), rounds=12, iterations=1, warmup_rounds=2)
    assert points.shape == (BATCH, 3, 2) and np.isfinite(points).all()
    if benchmark.stats is None:
        pytest.skip("benchmarks are disabled")
    RATES[label] = BATCH / benchmark.stats.stats.median
    benchmark.extra_info.update(fps=round(RATES[label], 1), bar_fps=BAR_FPS)
    line = f"\nLightPointNet {label}: {RATES[label]:.1f} FPS at batch {BATCH} (median), {RATES[label] / BAR_FPS:.2f}× the bar"
    if REFERENCE in RATES and label != REFERENCE:
        line += f", {RATES[label] / RATES[REFERENCE]:.2f}× {REFERENCE}"
        benchmark.extra_info["to_reference"] = round(RATES[label] / RATES[REFERENCE], 2)
    print(line)

