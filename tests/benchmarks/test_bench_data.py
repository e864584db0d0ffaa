"""Speed of the synthetic renderer on this machine's cores (issue 3: ≥ 200 crops/s, ≥ 20 full frames/s).

Figures are printed and stored in extra_info, not asserted:

    python -m pytest tests/benchmarks/test_data.py -q -s --benchmark-columns=median,min,rounds
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from benchbench.data.synthetic.stills import StillsSpec, generate_stills
from benchbench.data.synthetic.throughput import build_scenes, crop_jobs, render_all, render_pool

SEED, SCENES = 11, 8
CROPS, FRAMES = 400, 60


@pytest.fixture(scope="module")
def pool():
    with render_pool(SEED, SCENES) as workers:
        render_all(workers, [(i, None) for i in range(SCENES)] * 2)  # every worker has built its scenes
        yield workers


def _report(benchmark, what: str, count: int, bar: float) -> None:
    rate = count / benchmark.stats.stats.median
    benchmark.extra_info.update(per_s=round(rate, 1), bar_per_s=bar, ratio_to_bar=round(rate / bar, 2), cores=os.cpu_count())
    print(f"\n{what}: {rate:.1f}/s on {os.cpu_count()} cores (bar {bar:.0f}/s, {rate / bar:.2f}× the bar)")


def test_crop_rendering_rate(benchmark, pool) -> None:
    jobs = crop_jobs(build_scenes(SEED, SCENES), CROPS)
    pixels = benchmark.pedantic(render_all, args=(pool, jobs), rounds=3, warmup_rounds=1)
    assert pixels == CROPS * 256 * 256 * 3
    _report(benchmark, "256×256 crops", CROPS, 200.0)


def test_full_frame_rendering_rate(benchmark, pool) -> None:
    jobs = [(k % SCENES, None) for k in range(FRAMES)]
    pixels = benchmark.pedantic(render_all, args=(pool, jobs), rounds=3, warmup_rounds=1)
    assert pixels == FRAMES * 1920 * 1080 * 3
    _report(benchmark, "1920×1080 full frames", FRAMES, 20.0)


def test_still_generation_rate(benchmark, tmp_path: Path) -> None:
    """End to end: scene set-up, one full frame and five crops per scene, PNG + LabelMe JSON written."""
    specs = iter(StillsSpec(n_scenes=24, seed=s) for s in range(100))
    benchmark.pedantic(lambda: generate_stills(next(specs), tmp_path, progress=False), rounds=2, warmup_rounds=0)
    _report(benchmark, "generated crops (with their full frames, written)", 24 * 5, 200.0)
