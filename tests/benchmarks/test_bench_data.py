"""Speed of the synthetic renderer on this machine's cores, alone and in generation with its files written.

The bars: ≥ 200 crops/s and ≥ 20 full frames/s of rendering alone, and ≥ 150 crops/s of
generation (five crops a scene, each PNG and LabelMe JSON written; full frames are generated apart,
when `kind=full` asks for them), so that a first run's default stills are ready within about 45 s. Figures are printed and stored in
extra_info, not asserted; the generation test sets its rate beside the rendering rates measured
earlier in the same run, since absolute rates follow whatever else the machine is doing:

    python -m pytest tests/benchmarks/test_bench_data.py -q -s --benchmark-columns=median,min,rounds
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from benchbench.data.synthetic.stills import StillsSpec, generate_stills
from support.render_pool import build_scenes, crop_jobs, render_all, render_pool

SEED, SCENES = 11, 8
CROPS, FRAMES = 400, 60
GENERATED_SCENES, CROPS_PER_SCENE = 24, 5


@pytest.fixture(scope="module")
def pool():
    with render_pool(SEED, SCENES) as workers:
        render_all(workers, [(i, None) for i in range(SCENES)] * 2)  # every worker has built its scenes
        yield workers


@pytest.fixture(scope="module")
def rates() -> dict[str, float]:
    """The rates measured so far in this run, by what was measured."""
    return {}


def _report(benchmark, rates: dict[str, float], what: str, count: int, bar: float) -> float:
    """Print and store the rate of `count` items per benchmark round against its bar; returns the rate."""
    rate = count / benchmark.stats.stats.median
    rates[what] = rate
    benchmark.extra_info.update(per_s=round(rate, 1), bar_per_s=bar, ratio_to_bar=round(rate / bar, 2), cores=os.cpu_count())
    print(f"\n{what}: {rate:.1f}/s on {os.cpu_count()} cores (bar {bar:.0f}/s, {rate / bar:.2f}× the bar)")
    return rate


def test_crop_rendering_rate(benchmark, pool, rates) -> None:
    jobs = crop_jobs(build_scenes(SEED, SCENES), CROPS)
    pixels = benchmark.pedantic(render_all, args=(pool, jobs), rounds=3, warmup_rounds=1)
    assert pixels == CROPS * 256 * 256 * 3
    _report(benchmark, rates, "256×256 crops rendered", CROPS, 200.0)


def test_full_frame_rendering_rate(benchmark, pool, rates) -> None:
    jobs = [(k % SCENES, None) for k in range(FRAMES)]
    pixels = benchmark.pedantic(render_all, args=(pool, jobs), rounds=3, warmup_rounds=1)
    assert pixels == FRAMES * 1920 * 1080 * 3
    _report(benchmark, rates, "1920×1080 full frames rendered", FRAMES, 20.0)


def test_still_generation_rate(benchmark, rates, tmp_path: Path) -> None:
    """End to end: workers started, scenes built, five crops per scene, PNG + LabelMe JSON written."""
    specs = iter(StillsSpec(n_scenes=GENERATED_SCENES, seed=s) for s in range(100))
    benchmark.pedantic(lambda: generate_stills(next(specs), tmp_path, progress=False), rounds=2, warmup_rounds=0)
    rate = _report(benchmark, rates, "crops generated (written)", GENERATED_SCENES * CROPS_PER_SCENE, 150.0)
    crops = rates.get("256×256 crops rendered")
    if crops is None:
        print("rendering alone was not measured in this run: run the whole module for the ratio")
        return
    benchmark.extra_info.update(to_crop_rendering=round(rate / crops, 3))
    print(f"rendering alone: {crops:.1f} crops/s; generation with files written: {rate:.1f} crops/s, "
          f"{rate / crops:.3f}× crop rendering")
