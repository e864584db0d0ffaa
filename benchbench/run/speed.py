"""Speed of a detector: latency at batch 1, throughput at batch B, and the end-to-end pipeline rate.

Timings use time.perf_counter after warm-up calls. Metric names: latency_ms.p50,
latency_ms.p95, throughput_fps.b16, pipeline_fps (and threads, the backend's thread count).
"""

from __future__ import annotations

import math
import time
from typing import Callable, Iterable

import numpy as np

from benchbench.core.contracts import Box, Calibration, Detector, LearnedDetector, Predictor, Tracker
from benchbench.core.keypoints import uncrop_offset

PIPELINE_STAGES: tuple[str, ...] = ("read", "crop", "preprocess", "infer", "track")


def tile_batch(example: np.ndarray, batch: int) -> np.ndarray:
    """A batch of `batch` items made by repeating the items of `example` along axis 0."""
    repeats = math.ceil(batch / len(example))
    return np.ascontiguousarray(np.concatenate([example] * repeats)[:batch])


def time_calls(call: Callable[[], object], warmup: int, repeats: int) -> np.ndarray:
    """Seconds of each of `repeats` calls after `warmup` untimed ones."""
    for _ in range(warmup):
        call()
    seconds = np.empty(repeats)
    for index in range(repeats):
        start = time.perf_counter()
        call()
        seconds[index] = time.perf_counter() - start
    return seconds


def measure_speed(
    predict: Callable[[np.ndarray], np.ndarray],
    example: np.ndarray,
    warmup: int = 5,
    repeats: int = 30,
    batch: int = 16,
    threads: int | None = None,
) -> dict[str, float]:
    """latency_ms.p50/.p95 at batch 1 and throughput_fps.b<batch> of `predict` on copies of `example`."""
    if repeats < 1 or batch < 1:
        raise ValueError(f"repeats and batch must be at least 1, got {repeats} and {batch}")
    one = np.ascontiguousarray(example[:1])
    latency = time_calls(lambda: predict(one), warmup, repeats) * 1000.0
    many = tile_batch(example, batch)
    # a batch call costs ~batch single calls: fewer repeats keep the measurement as long as the latency one
    batched = time_calls(lambda: predict(many), max(1, warmup // 5), max(3, repeats // 4))
    result = {
        "latency_ms.p50": float(np.percentile(latency, 50)),
        "latency_ms.p95": float(np.percentile(latency, 95)),
        f"throughput_fps.b{batch}": float(batch / np.median(batched)),
    }
    known = threads if threads is not None else getattr(predict, "threads", None)
    if known is not None:
        result["threads"] = float(known)
    return result


def pipeline_fps(
    frames: Iterable[np.ndarray],
    box: Box,
    detector: Detector,
    tracker: Tracker,
    calibration: Calibration,
    predictor: Predictor | None = None,
    warmup: int = 5,
) -> dict[str, float]:
    """End-to-end frames per second (read frame, crop, preprocess, infer + decode, track) and each stage's median ms.

    `frames` yields full frames (H×W×3 uint8 RGB); reading one is timed as the read stage, so a
    video reader counts its decoding. Learned detectors run `predictor` on `detector.preprocess`;
    other detectors (or predictor None) run `detector.predict`, timed as infer. The first `warmup`
    frames go through the pipeline untimed.
    """
    x, y, w, h = (int(v) for v in box)
    learned = predictor is not None and isinstance(detector, LearnedDetector)
    tracker.reset(calibration)
    stages: dict[str, list[float]] = {stage: [] for stage in PIPELINE_STAGES}
    source = iter(frames)
    index = 0
    while True:
        t_start = time.perf_counter()
        frame = next(source, None)
        if frame is None:
            break
        t_read = time.perf_counter()
        crop = np.ascontiguousarray(frame[y : y + h, x : x + w])[None]
        t_crop = time.perf_counter()
        if learned:
            inputs = detector.preprocess(crop)
            t_pre = time.perf_counter()
            points = predictor(inputs)[0]
        else:
            t_pre = t_crop
            points = detector.predict(crop)[0]
        t_infer = time.perf_counter()
        tracker.update(uncrop_offset(points, (x, y)), index / calibration.fps)
        t_end = time.perf_counter()
        if index >= warmup:
            for stage, seconds in zip(PIPELINE_STAGES, (t_read - t_start, t_crop - t_read, t_pre - t_crop,
                                                        t_infer - t_pre, t_end - t_infer)):
                stages[stage].append(seconds)
        index += 1
    timed = len(stages["read"])
    if timed == 0:
        raise ValueError(f"pipeline_fps needs more than warmup={warmup} frames, got {index}")
    total = sum(sum(values) for values in stages.values())
    result = {"pipeline_fps": timed / total, "pipeline_frames": float(timed)}
    result.update({f"pipeline_ms.{stage}": float(np.median(values) * 1000.0) for stage, values in stages.items()})
    return result
