"""Speed of a detector: latency at batch 1 and throughput at batch B.

Timings use time.perf_counter after warm-up calls, each measurement bounded by a time budget. Metric names: latency_ms.p50,
latency_ms.p95, throughput_fps.b16 (and threads, the backend's thread count). The end-to-end
rate, pipeline_fps, is the pipeline's own figure (benchbench.run.pipeline).
"""

from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np
from tqdm import tqdm


def tile_batch(example: np.ndarray, batch: int) -> np.ndarray:
    """A batch of `batch` items made by repeating the items of `example` along axis 0."""
    repeats = math.ceil(batch / len(example))
    return np.ascontiguousarray(np.concatenate([example] * repeats)[:batch])


def time_calls(call: Callable[[], object], warmup: int, repeats: int, budget_s: float = math.inf,
               progress: Callable[[int], object] | None = None) -> np.ndarray:
    """Seconds of each of up to `repeats` calls after `warmup` untimed ones, ending early once the timed calls
    have taken `budget_s` (at least one call is timed); `progress(1)` after each call."""
    for _ in range(warmup):
        call()
    seconds = []
    while len(seconds) < repeats and (not seconds or sum(seconds) < budget_s):
        start = time.perf_counter()
        call()
        seconds.append(time.perf_counter() - start)
        if progress is not None:
            progress(1)
    return np.asarray(seconds)


def measure_speed(
    predict: Callable[[np.ndarray], np.ndarray],
    example: np.ndarray,
    warmup: int = 5,
    repeats: int = 30,
    batch: int = 16,
    threads: int | None = None,
    budget_s: float = math.inf,
    label: str = "",
) -> dict[str, float]:
    """latency_ms.p50/.p95 at batch 1 and throughput_fps.b<batch> of `predict` on copies of `example`, each
    measurement within `budget_s` seconds of timed calls; a progress bar named `label` where one is given."""
    if repeats < 1 or batch < 1:
        raise ValueError(f"repeats and batch must be at least 1, got {repeats} and {batch}")
    one = np.ascontiguousarray(example[:1])
    many = tile_batch(example, batch)
    # a batch call costs ~batch single calls: fewer repeats keep the measurement as long as the latency one
    batch_warmup, batch_repeats = max(1, warmup // 5), max(3, repeats // 4)
    with tqdm(total=repeats + batch_repeats, desc=label, unit="call", disable=not label, leave=False) as bar:
        latency = time_calls(lambda: predict(one), warmup, repeats, budget_s, bar.update) * 1000.0
        bar.total = len(latency) + batch_repeats
        batched = time_calls(lambda: predict(many), batch_warmup, batch_repeats, budget_s, bar.update)
    result = {
        "latency_ms.p50": float(np.percentile(latency, 50)),
        "latency_ms.p95": float(np.percentile(latency, 95)),
        f"throughput_fps.b{batch}": float(batch / np.median(batched)),
    }
    known = threads if threads is not None else getattr(predict, "threads", None)
    if known is not None:
        result["threads"] = float(known)
    return result
