"""Rendering on worker processes: spawned, one OpenCV thread each, and a clear error where one dies."""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Callable, Iterable, Iterator, TypeVar

import cv2

Job = TypeVar("Job")
Result = TypeVar("Result")

WORKER_DIED = (
    "a worker process died while rendering (its error is printed above). Where this runs from a "
    "script, guard the script's top level with `if __name__ == \"__main__\":`: worker processes are "
    "spawned, and each imports the script that started them."
)


def single_threaded() -> None:
    """Worker initialiser: OpenCV on one thread, since the processes share the cores."""
    cv2.setNumThreads(1)


def worker_count(workers: int) -> int:
    """The number of worker processes `workers` asks for: itself, or one per core where 0."""
    return workers or os.cpu_count() or 1


def render_parallel(function: Callable[[Job], Result], jobs: Iterable[Job], workers: int,
                    chunksize: int = 4) -> Iterator[Result]:
    """function(job) for every job, in order, on `workers` spawned processes (0: one per core; 1: in this process)."""
    workers = worker_count(workers)
    if workers == 1:
        yield from map(function, jobs)
        return
    try:
        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"), initializer=single_threaded) as pool:
            yield from pool.map(function, jobs, chunksize=chunksize)
    except BrokenProcessPool as exc:
        raise RuntimeError(WORKER_DIED) from exc
