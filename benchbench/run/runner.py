"""One run: dataset → corruption → [RoI crop] → detector → tracker → metrics → JSON record."""

from __future__ import annotations

import itertools
import time
import traceback
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from benchbench.core.config import build_plugin, check_run_config
from benchbench.core.contracts import (
    Backend,
    BackendUnavailable,
    Box,
    Calibration,
    Corruption,
    Dataset,
    Detector,
    LearnedDetector,
    MissingWeights,
    RoiLocator,
    Sample,
    Tracker,
    TrackStep,
)
from benchbench.core.frames import frame_points, full_frame_columns, points_to_columns
from benchbench.core.keypoints import CROP_SIZE, crop_offset
from benchbench.core.registry import PIPELINE_AXES, find_plugin
from benchbench.metrics.bins import nan_points, point_metrics
from benchbench.metrics.roi import roi_hit_rate
from benchbench.metrics.sequence import sequence_metrics
from benchbench.metrics.stills import stills_metrics
from benchbench.nn.complexity import detector_complexity
from benchbench.plots.video import write_tracked_video
from benchbench.run.contracts_check import check_corrupted, check_step, checked_points
from benchbench.run.locks import KeyBusy, key_lock
from benchbench.run.records import environment, find_ok_record, run_key, store_record
from benchbench.run.speed import measure_speed


@dataclass
class Stages:
    """The plugins of one run, built from its config."""

    dataset: Dataset
    corruption: Corruption
    roi: RoiLocator
    detector: Detector
    backend: Backend
    tracker: Tracker

    def fingerprints(self) -> dict[str, str]:
        """Content hashes of what the plugins bring beyond their configs (data, weights)."""
        return {axis: getattr(self, axis).fingerprint() for axis in PIPELINE_AXES}

    @cached_property
    def names(self) -> dict[str, str]:
        """Each axis's plugin with its distribution ("detector 'x' (dist 0.1.0)"), as violation messages name it."""
        return {axis: find_plugin(axis, getattr(self, axis).config.name).describe() for axis in PIPELINE_AXES}


def build_stages(cfg: DictConfig) -> Stages:
    """Instantiate every stage of a run from its config."""
    return Stages(**{axis: build_detector(cfg[axis]) if axis == "detector" else build_plugin(axis, cfg[axis])
                     for axis in PIPELINE_AXES})


def build_detector(config: DictConfig) -> Detector:
    """The run's detector; a learned one without weights is trained first where detector.auto_train is set."""
    try:
        return build_plugin("detector", config)
    except MissingWeights:
        if not config.get("auto_train", False):
            raise
        from benchbench.train.trainer import train_detector

        weights = train_detector(str(config.name), profile="full")
        return build_plugin("detector", {**OmegaConf.to_container(config, resolve=True), "weights": str(weights)})


def run(cfg: DictConfig, run_dir: Path) -> dict[str, Any]:
    """Run one configuration and write its record; returns the record (also for skipped runs)."""
    config = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(config, dict)
    started = datetime.now(timezone.utc)
    record: dict[str, Any] = {
        "schema": 1,
        "axes": {axis: config[axis]["name"] for axis in PIPELINE_AXES},
        "config": config,
        "started": started.isoformat(),
        "artifacts": {"run_dir": str(run_dir)},
        "metrics": {},
    }
    fingerprints: dict[str, str] = {}
    # the key's lock is held from the check for an ok record to the write of this run's record, so
    # that two processes never both run one key
    with ExitStack() as held:
        try:
            check_run_config(cfg, PIPELINE_AXES)
            stages = build_stages(cfg)
            fingerprints = stages.fingerprints()
            record["key"] = run_key(config, fingerprints)
            held.enter_context(key_lock(cfg.output.dir, record["key"]))
            existing = None if cfg.force else find_ok_record(cfg.output.dir, record["key"])
            if existing is not None:
                existing["skipped"] = True
                return existing
            record["metrics"], record["timings"], frames = evaluate(stages, cfg, run_dir)
            predictions = run_dir / "predictions.csv"
            frames.to_csv(predictions, index=False)
            record["artifacts"]["predictions"] = str(predictions)
            record["status"] = "ok"
        except KeyBusy as exc:
            return {**record, "status": "skipped", "skipped": True, "skip_reason": str(exc)}
        except (BackendUnavailable, MissingWeights) as exc:  # not a fault of the run: the message says what it needs
            record.update(status="unavailable", error=str(exc))
        except Exception as exc:  # a failing run is recorded, so that a sweep goes on
            record.update(status="failed", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
        record.setdefault("key", run_key(config, fingerprints))
        # Collected once, here, for runs that ran or failed: a skipped one returned above without paying
        # for the `git` subprocess.
        record["environment"] = environment()
        record["fingerprints"] = fingerprints
        record["finished"] = datetime.now(timezone.utc).isoformat()
        record["artifacts"]["record"] = str(store_record(cfg.output.dir, record))
    return record


def evaluate(stages: Stages, cfg: DictConfig, run_dir: Path) -> tuple[dict[str, float], dict[str, float], pd.DataFrame]:
    """Push every sample through the stages; metrics, timings and the per-frame table."""
    fit_split = stages.detector.fit_split
    # Datasets of sequences have no splits: a detector then calibrates in begin_sequence only.
    if fit_split and "split" in cfg.dataset:
        train_cfg = OmegaConf.merge(cfg.dataset, {"split": fit_split})
        stages.detector.fit(list(build_plugin("dataset", train_cfg)))
    loop = Loop(
        stages=stages,
        predict=make_predict(stages.detector, stages.backend),
        detector_size=stages.detector.input_size,
        batch_size=cfg.batch_size,
        video_dir=run_dir / "videos" if cfg.output.video else None,
    )
    samples = itertools.islice(iter(stages.dataset), cfg.limit) if cfg.limit else iter(stages.dataset)
    total = min(len(stages.dataset), cfg.limit) if cfg.limit else len(stages.dataset)
    rows: list[dict[str, Any]] = []
    corrupted = corrupt_all(samples, stages, cfg.corruption.severity, cfg.seed, loop.clock)
    with tqdm(total=total, desc="frames", unit="frame", leave=False) as bar:
        for sequence, group in group_by_sequence(corrupted):
            rows.extend(loop.run_group(sequence, group))
            bar.update(len(rows) - bar.n)
    if not rows:
        raise ValueError(f"dataset {stages.dataset.config.name!r} yielded no samples")
    frames = pd.DataFrame(rows)
    frames = pd.concat([frames] + [full_frame_columns(frames, p) for p in ("gt", "raw", "pred")], axis=1)
    metrics = frame_metrics(frames)
    metrics.update(detector_complexity(stages.detector))
    seconds = loop.clock.seconds
    metrics["pipeline_fps"] = len(frames) / seconds if seconds > 0 else float("nan")
    if cfg.speed.enabled:
        metrics.update(measure_detector_speed(stages.detector, loop.predict, cfg))
    timings = {"pipeline_s": seconds, "frames": float(len(frames))}
    return metrics, timings, frames


def make_predict(detector: Detector, backend: Backend) -> Callable[[np.ndarray], np.ndarray]:
    """uint8 N×H×W×3 images -> N×3×2 points, through the backend for learned detectors."""
    if not isinstance(detector, LearnedDetector):
        return detector.predict
    predictor = backend.prepare(detector)

    def predict(images: np.ndarray) -> np.ndarray:
        return np.asarray(predictor(detector.preprocess(images)), dtype=np.float32)

    # measure_speed records the backend's thread count from this attribute
    predict.threads = getattr(predictor, "threads", None)  # type: ignore[attr-defined]
    return predict


def corrupt_all(
    samples: Iterable[Sample], stages: Stages, severity: int, seed: int, clock: PipelineClock
) -> Iterator[Sample]:
    """Each sample with the run's corruption applied (checked against its contract), its rng derived from the run seed and its index."""
    for index, sample in enumerate(samples):
        rng = np.random.default_rng([seed, index])
        with clock.excluded():
            result = stages.corruption(sample.image, severity, rng, sample.keypoints)
            check_corrupted(sample.image, sample.keypoints, result, f"{stages.names['corruption']} on {sample.meta.source}")
        image, keypoints = result
        yield Sample(image=image, keypoints=keypoints, meta=sample.meta)


def group_by_sequence(samples: Iterable[Sample]) -> Iterator[tuple[str | None, Iterator[Sample]]]:
    """Consecutive frames of one sequence as one group (its name, its frames); runs of stills as group None."""
    for name, group in itertools.groupby(samples, key=lambda s: s.meta.sequence):
        yield name, group


class PipelineClock:
    """Adds up the time spent in the pipeline proper (reading, cropping, detecting, tracking).

    Re-entrant: only the outermost `with clock:` counts; work inside `clock.excluded()` (the
    corruptions, which stand for the world rather than the pipeline) is taken out again.
    """

    def __init__(self) -> None:
        self.seconds = 0.0
        self._depth = 0
        self._start = 0.0

    def __enter__(self) -> "PipelineClock":
        if self._depth == 0:
            self._start = time.perf_counter()
        self._depth += 1
        return self

    def __exit__(self, *exc: object) -> None:
        self._depth -= 1
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._start

    @contextmanager
    def excluded(self) -> Iterator[None]:
        """Time spent in this block does not count, even inside a counted block."""
        start = time.perf_counter()
        try:
            yield
        finally:
            if self._depth > 0:
                self.seconds -= time.perf_counter() - start


@dataclass
class Loop:
    """The per-frame loop of a run: RoI crop, detection in batches, tracking, timing, optional video."""

    stages: Stages
    predict: Callable[[np.ndarray], np.ndarray]
    detector_size: tuple[int, int] | None
    batch_size: int
    video_dir: Path | None = None
    clock: PipelineClock = field(default_factory=PipelineClock)

    def run_group(self, sequence: str | None, group: Iterable[Sample]) -> list[dict[str, Any]]:
        """Detect and track one sequence, or a run of stills (each on its own, detected in batches)."""
        return self.run_sequence(group) if sequence is not None else self.run_stills(group)

    def needs_crop(self, sample: Sample) -> bool:
        """Whether a sample is a full frame the RoI stage must crop to the detector's input size."""
        return self.detector_size is not None and sample.image.shape[:2] != tuple(self.detector_size)[::-1]

    def crop(self, sample: Sample, needs_crop: bool) -> tuple[Sample, Box | None]:
        """The RoI crop of a sample and its box, or the sample itself where it needs none."""
        return crop_sample(sample, self.stages.roi) if needs_crop else (sample, None)

    def detect_and_track(self, pairs: list[tuple[Sample, Box | None]], reset_each: bool) -> list[dict[str, Any]]:
        """Rows of one batch of (crop, box): the detector on all crops at once, then the tracker frame by frame."""
        crops = [c for c, _ in pairs]
        stages = self.stages
        raw = checked_points(self.predict(np.stack([c.image for c in crops])), len(crops), stages.names["detector"])
        rows = []
        for (crop, box), points in zip(pairs, raw):
            if reset_each:
                stages.tracker.reset(Calibration(mm_per_px=crop.meta.mm_per_px, fps=crop.meta.fps or 30.0))
            step = check_step(stages.tracker.update(points, crop.meta.time_s), f"{stages.names['tracker']} on {crop.meta.source}")
            rows.append(frame_row(crop, box, points, step))
        return rows

    def run_stills(self, stills: Iterable[Sample]) -> list[dict[str, Any]]:
        """Stills in batches; RoI calibration and tracker reset before each one, as each stands alone."""
        stages = self.stages
        rows: list[dict[str, Any]] = []
        stream = iter(stills)
        while True:
            with self.clock:
                batch = list(itertools.islice(stream, self.batch_size))
                if not batch:
                    return rows
                pairs = []
                for sample in batch:
                    needs_crop = self.needs_crop(sample)
                    if needs_crop:
                        stages.roi.calibrate([sample])
                    pairs.append(self.crop(sample, needs_crop))
                rows.extend(self.detect_and_track(pairs, reset_each=True))

    def run_sequence(self, frames: Iterable[Sample]) -> list[dict[str, Any]]:
        """Calibrate the RoI and the detector and reset the tracker on a sequence's first frames, then detect and track it."""
        stages = self.stages
        frames = iter(frames)
        with self.clock:
            head = list(itertools.islice(frames, max(1, int(stages.roi.config.calibration_frames))))
            first = head[0]
            stages.tracker.reset(Calibration(mm_per_px=first.meta.mm_per_px, fps=first.meta.fps or 30.0))
            needs_crop = self.needs_crop(first)
            if needs_crop:
                stages.roi.calibrate(head)
            head_crops = [self.crop(s, needs_crop) for s in head]
            stages.detector.begin_sequence([c for c, _ in head_crops])
        rows: list[dict[str, Any]] = []
        kept: list[np.ndarray] = []
        stream = itertools.chain(head_crops, (self.crop(s, needs_crop) for s in frames))
        while True:
            with self.clock:
                batch = list(itertools.islice(stream, self.batch_size))
                if not batch:
                    break
                rows.extend(self.detect_and_track(batch, reset_each=False))
            if self.video_dir is not None:
                kept.extend(c.image for c, _ in batch)
        if self.video_dir is not None:
            self.write_video(first, kept, pd.DataFrame(rows))
        return rows

    def write_video(self, first: Sample, images: list[np.ndarray], rows: pd.DataFrame) -> Path:
        """The RoI video of one sequence with its tracked points drawn (like Fig. 12 of the paper)."""
        assert self.video_dir is not None
        path = self.video_dir / f"{first.meta.sequence}.mp4"
        return write_tracked_video(images, frame_points(rows, "pred"), rows["verdict"].tolist(), path,
                                   fps=first.meta.fps or 30.0, mm_per_px=first.meta.mm_per_px)


def crop_sample(sample: Sample, roi: RoiLocator) -> tuple[Sample, Box]:
    """The RoI crop of a full-frame sample, its keypoints in crop pixels, and the box used."""
    x, y, w, h = (int(v) for v in roi.box(sample))
    height, width = sample.image.shape[:2]
    if x < 0 or y < 0 or x + w > width or y + h > height:
        raise ValueError(f"RoI box {(x, y, w, h)} of {sample.meta.source} lies outside the {width}×{height} frame")
    keypoints = None if sample.keypoints is None else crop_offset(sample.keypoints, (x, y))
    return Sample(image=np.ascontiguousarray(sample.image[y : y + h, x : x + w]), keypoints=keypoints, meta=sample.meta), (x, y, w, h)


def frame_row(sample: Sample, box: Box | None, raw: np.ndarray, step: TrackStep) -> dict[str, Any]:
    """One row of the predictions table."""
    meta = sample.meta
    row: dict[str, Any] = {
        "source": meta.source,
        "sequence": meta.sequence or "",
        "frame": meta.frame,
        "time_s": meta.time_s,
        "fps": meta.fps if meta.fps is not None else float("nan"),
        "mm_per_px": meta.mm_per_px,
        "corner_case": meta.corner_case or "",
        "group": meta.group or "",
    }
    row.update(zip(("roi_x", "roi_y", "roi_w", "roi_h"), box or (0, 0, 0, 0)))
    row.update(points_to_columns("gt", sample.keypoints))
    row.update(points_to_columns("raw", raw))
    row.update(points_to_columns("pred", step.points))
    row["verdict"] = step.verdict
    row["fired_rules"] = ";".join(step.fired_rules)
    return row


def frame_metrics(frames: pd.DataFrame) -> dict[str, float]:
    """Accuracy of the tracked points against ground truth, and sequence metrics where there are sequences."""
    metrics: dict[str, float] = {}
    labelled = frames[frames["gt_P_w_x"].notna()]
    if len(labelled):
        metrics.update(point_metrics(frame_points(labelled, "pred"), frame_points(labelled, "gt"), labelled["mm_per_px"].to_numpy()))
        cropped = labelled[labelled["roi_w"] > 0]
        if len(cropped):
            boxes = cropped[["roi_x", "roi_y", "roi_w", "roi_h"]].to_numpy()
            metrics["roi_hit_rate"] = roi_hit_rate(frame_points(cropped, "gt", full_frame=True), boxes)
    metrics["n_frames"] = float(len(frames))
    # NaN points of every frame, labelled or not: the tracked ones and the detector's own
    metrics["n_nan_points"] = float(nan_points(frame_points(frames, "pred")))
    metrics["n_nan_points.raw"] = float(nan_points(frame_points(frames, "raw")))
    if (frames["sequence"] != "").any():
        metrics.update(sequence_metrics(frames[frames["sequence"] != ""]))
    elif len(labelled):
        metrics.update(stills_metrics(labelled))
    return metrics


def measure_detector_speed(detector: Detector, predict: Callable[[np.ndarray], np.ndarray], cfg: DictConfig) -> dict[str, float]:
    """Latency and throughput of the detector on this run's backend."""
    size = detector.input_size or (CROP_SIZE, CROP_SIZE)
    example = np.random.default_rng(cfg.seed).integers(0, 256, (1, size[1], size[0], 3), dtype=np.uint8)
    return measure_speed(predict, example, warmup=cfg.speed.warmup, repeats=cfg.speed.repeats, batch=cfg.speed.batch)
