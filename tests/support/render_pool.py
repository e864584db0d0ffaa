"""Rendering many windows of a few fixed scenes on all cores: what the renderer's speed benchmark measures."""

from __future__ import annotations

import multiprocessing as mp
from contextlib import contextmanager
from typing import Iterator

import numpy as np

from benchbench.data.synthetic.projection import frame_keypoints
from benchbench.data.synthetic.raster import Window
from benchbench.data.synthetic.render import render
from benchbench.data.synthetic.sampling import sample_scene
from benchbench.data.synthetic.scene import Scene, build_scene
from benchbench.data.workers import single_threaded, worker_count

_scenes: list[Scene] = []


def build_scenes(seed: int, count: int) -> list[Scene]:
    """`count` random scenes drawn from one seed."""
    rng = np.random.default_rng(seed)
    return [build_scene(sample_scene(rng)) for _ in range(count)]


def _init(seed: int, count: int) -> None:
    """Worker set-up: single-threaded OpenCV, the scenes built once."""
    single_threaded()
    _scenes[:] = build_scenes(seed, count)


def _render(job: tuple[int, Window | None]) -> int:
    """Render one window of one prepared scene; returns its pixel count."""
    index, window = job
    return int(render(_scenes[index], window=window).size)


def crop_jobs(scenes: list[Scene], count: int, seed: int = 0) -> list[tuple[int, Window]]:
    """`count` 256×256 windows around the points of the scenes, at varied offsets."""
    rng = np.random.default_rng(seed)
    centres = [np.round(frame_keypoints(s).mean(axis=0)).astype(int) for s in scenes]
    jobs = []
    for k in range(count):
        i = k % len(scenes)
        dx, dy = rng.integers(-60, 61, 2)
        jobs.append((i, (int(centres[i][0] - 128 + dx), int(centres[i][1] - 128 + dy), 256, 256)))
    return jobs


@contextmanager
def render_pool(seed: int, count: int, workers: int = 0) -> Iterator[mp.pool.Pool]:
    """A pool of workers (default: one per core), each holding the same `count` scenes."""
    ctx = mp.get_context("spawn")
    with ctx.Pool(worker_count(workers), initializer=_init, initargs=(seed, count)) as pool:
        yield pool


def render_all(pool: mp.pool.Pool, jobs: list[tuple[int, Window | None]]) -> int:
    """Render every job on the pool; returns the total pixel count."""
    return sum(pool.map(_render, jobs, chunksize=max(1, len(jobs) // 16)))
