"""Rendering the named synthetic sequences into the labelled-sequence layout, cached, on all cores."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from tqdm import tqdm

from benchbench.core import paths
from benchbench.core.hashing import key_of
from benchbench.data.cache import cached_folder, without_defaults
from benchbench.data.synthetic.geometry import DEFAULT_WHEEL_POINT
from benchbench.data.sequence_layout import SequenceWriter, gt_row
from benchbench.data.synthetic.sequences import SequencePlan, SequencesSpec, plan_sequence
from benchbench.data.workers import render_parallel

GENERATOR_VERSION = "sequences-3"
"""Bump when rendered sequences change: it is part of the cache key."""

_plans: dict[tuple, SequencePlan] = {}


def sequences_root(spec: SequencesSpec, cache_dir: str | Path | None = None) -> Path:
    """The cache folder holding one subfolder per named sequence of this spec."""
    key = without_defaults({**dataclasses.asdict(spec), "version": GENERATOR_VERSION}, wheel_point=DEFAULT_WHEEL_POINT)
    key.pop("names")
    return paths.cache_dir(cache_dir) / "synthetic" / f"sequences-{key_of(key)}"


def _plan(spec: SequencesSpec, name: str) -> SequencePlan:
    """The plan of a sequence, kept per process so its scenes are built once."""
    key = (tuple(sorted(dataclasses.asdict(spec).items(), key=str)).__repr__(), name)
    if key not in _plans:
        _plans.clear()
        _plans[key] = plan_sequence(spec, name)
    return _plans[key]


def _render(job: tuple[SequencesSpec, str, int]) -> np.ndarray:
    """Pool entry point: one full frame."""
    spec, name, frame = job
    return _plan(spec, name).render(frame)


def generate_sequence(spec: SequencesSpec, name: str, cache_dir: str | Path | None = None, workers: int = 0,
                      progress: bool = True) -> Path:
    """The folder of one named sequence (video or PNGs + gt.csv + meta.json), rendered unless cached."""

    def fill(tmp: Path) -> None:
        plan = plan_sequence(spec, name)
        cam = plan.params.camera
        writer = SequenceWriter(tmp, spec.format, spec.fps, (cam.width, cam.height))
        jobs = [(spec, name, i) for i in range(plan.frames)]
        bar = tqdm(total=plan.frames, desc=f"sequence {name}", unit="frame", disable=not progress)
        for frame in render_parallel(_render, jobs, workers):
            writer.add(frame)
            bar.update()
        bar.close()
        m = plan.motion
        rows = [gt_row(i, float(m.time_s[i]), plan.keypoints(i), plan.displacement_mm(i), float(m.speed_kmh[i]),
                       plan.corner_case(i)) for i in range(plan.frames)]
        writer.finish(rows, {**plan.meta(), "generator": GENERATOR_VERSION, "format": spec.format})

    return cached_folder(sequences_root(spec, cache_dir) / name, fill)
