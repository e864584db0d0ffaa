"""One run: dataset → corruption → [RoI crop] → detector → tracker → metrics → JSON record."""

from __future__ import annotations

import itertools
import json
import sys
import traceback
from contextlib import ExitStack
from dataclasses import dataclass
from functools import cached_property
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Iterable, Iterator

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from benchbench.core.config import build_plugin
from benchbench.core.contracts import (
    Backend,
    BackendUnavailable,
    Corruption,
    Dataset,
    Detector,
    ImagePredictor,
    LearnedDetector,
    MissingWeights,
    Refiner,
    RoiLocator,
    Sample,
    Tracker,
)
from benchbench.core.frames import ROI_COLUMNS, frame_points, with_full_frame_columns
from benchbench.core.keypoints import CROP_SIZE
from benchbench.core.registry import PIPELINE_AXES, find_plugin
from benchbench.metrics.bins import nan_points, point_metrics
from benchbench.metrics.roi import roi_hit_rate
from benchbench.metrics.sequence import sequence_metrics
from benchbench.metrics.stills import stills_metrics
from benchbench.nn.complexity import pipeline_complexity
from benchbench.records.files import find_ok_record, records_dir, run_key, store_record
from benchbench.records.record import SKIPPED, RunRecord
from benchbench.run.contracts_check import check_corrupted
from benchbench.run.label_check import wheel_point_warning
from benchbench.run.locks import KeyBusy, key_lock
from benchbench.run.pipeline import Loop, WorldTime
from benchbench.run.schema import SpeedConfig, check_run_config
from benchbench.run.environment import environment
from benchbench.run.speed import measure_speed


@dataclass
class Stages:
    """The plugins of one run, built from its config."""

    dataset: Dataset
    corruption: Corruption
    roi: RoiLocator
    detector: Detector
    refiner: Refiner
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
    # the detector first: a network without weights is known before a dataset generates its data
    detector = build_detector(cfg.detector)
    return Stages(detector=detector, **{axis: build_plugin(axis, cfg[axis]) for axis in PIPELINE_AXES if axis != "detector"})


def build_detector(config: DictConfig) -> Detector:
    """The run's detector; a learned one without weights is trained first where detector.auto_train is set."""
    try:
        return build_plugin("detector", config)
    except MissingWeights:
        if not config.get("auto_train", False):
            raise
        from benchbench.training.detector import train_detector

        weights = train_detector(str(config.name), profile="full")
        return build_plugin("detector", {**OmegaConf.to_container(config, resolve=True), "weights": str(weights)})


def run(cfg: DictConfig, run_dir: Path) -> RunRecord:
    """Run one configuration and write its record; returns the record (also for skipped runs)."""
    config = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(config, dict)
    record = RunRecord(
        key="",  # known once the stages give their fingerprints
        status="failed",  # until it finishes
        axes={axis: config[axis]["name"] for axis in PIPELINE_AXES},
        config=config,
        started=datetime.now(timezone.utc).isoformat(),
        artifacts={"run_dir": artifact_path(run_dir, cfg.output.dir)},
    )
    fingerprints: dict[str, str] = {}
    # the key's lock is held from the check for an ok record to the write of this run's record, so
    # that two processes never both run one key
    with ExitStack() as held:
        try:
            check_run_config(cfg, PIPELINE_AXES)
            stages = build_stages(cfg)
            warning = wheel_point_warning(stages.detector, stages.dataset)
            if warning:
                record.warnings = [warning]
            fingerprints = stages.fingerprints()
            record.key = run_key(config, fingerprints)
            held.enter_context(key_lock(cfg.output.dir, record.key))
            existing = None if cfg.force else find_ok_record(cfg.output.dir, record.key)
            if existing is not None:
                existing.skip_reason = "ok record exists; force=true reruns"
                return existing
            record.metrics, record.timings, frames = evaluate(stages, cfg, run_dir)
            predictions = run_dir / "predictions.csv"
            frames.to_csv(predictions, index=False)
            record.artifacts["predictions"] = artifact_path(predictions, cfg.output.dir)
            record.status = "ok"
        except KeyBusy as exc:
            record.status, record.skip_reason = SKIPPED, str(exc)
            return record
        except (BackendUnavailable, MissingWeights) as exc:  # not a fault of the run: the message says what it needs
            record.status, record.error = "unavailable", str(exc)
        except KeyboardInterrupt:
            raise
        # BaseException: a plugin's sys.exit() or other non-Exception escape is its run's failure, not the sweep's end
        except BaseException as exc:  # a failing run is recorded, so that a sweep goes on
            record.status, record.error = "failed", f"{type(exc).__name__}: {exc}"
            record.traceback = traceback.format_exc()
        record.key = record.key or run_key(config, fingerprints)
        # Collected once, here, for runs that ran or failed: a skipped one returned above without paying
        # for the `git` subprocess.
        record.environment = environment()
        record.fingerprints = fingerprints
        record.finished = datetime.now(timezone.utc).isoformat()
        keep_record(cfg.output.dir, record)
    return record


def artifact_path(path: Path, output_dir: str) -> str:
    """How a record names a file of its run: relative to the results folder (output.dir) that holds both, so a
    results folder moved or committed keeps its links and names no machine's folders; else as given."""
    try:
        return Path(path).resolve().relative_to(Path(output_dir).resolve()).as_posix()
    except ValueError:  # a run folder outside output.dir (hydra.run.dir set elsewhere)
        return str(path)


def keep_record(output_dir: str, record: RunRecord) -> None:
    """Write a finished run's record; where it cannot be written, the run is failed and its numbers printed."""
    try:
        record.artifacts["record"] = str(store_record(output_dir, record))
    except OSError as exc:
        # the numbers were computed: they go to stderr rather than being lost with the record
        unwritten = f"record not written under {records_dir(output_dir)}: {type(exc).__name__}: {exc}"
        record.status, record.error = "failed", "; ".join(filter(None, [record.error, unwritten]))
        print(f"benchbench: {record.error}; the run's metrics: "
              f"{json.dumps(record.metrics, sort_keys=True, default=str)}", file=sys.stderr)


def evaluate(stages: Stages, cfg: DictConfig, run_dir: Path) -> tuple[dict[str, float], dict[str, float], pd.DataFrame]:
    """Push every sample through the stages; metrics, timings and the per-frame table."""
    fit_split = stages.detector.fit_split
    # Datasets of sequences have no splits: a detector then calibrates in begin_sequence only.
    if fit_split and "split" in cfg.dataset:
        train_cfg = OmegaConf.merge(cfg.dataset, {"split": fit_split})
        stages.detector.fit(fit_samples(stages.detector, build_plugin("dataset", train_cfg), stages.names["detector"]))
    loop = Loop(
        roi=stages.roi,
        detector=stages.detector,
        tracker=stages.tracker,
        predict=make_predict(stages.detector, stages.backend),
        batch_size=cfg.batch_size,
        refiner=stages.refiner,
        names=stages.names,
        video_dir=run_dir / "videos" if cfg.output.video else None,
    )
    loop.warm_up(cfg.speed.warmup)
    samples = limited_samples(stages.dataset, cfg.limit)
    total = min(len(stages.dataset), cfg.limit) if cfg.limit else len(stages.dataset)
    world = WorldTime()
    corrupted = corrupt_all(samples, stages, cfg.corruption.severity, cfg.seed, world)
    with tqdm(total=total, desc="frames", unit="frame", leave=False) as bar:
        rows = loop.run(corrupted, world, progress=bar.update)
    if not rows:
        raise ValueError(f"dataset {stages.dataset.config.name!r} yielded no samples")
    frames = with_full_frame_columns(pd.DataFrame(rows))
    metrics = frame_metrics(frames)
    metrics.update(pipeline_complexity(stages.detector, stages.refiner))
    metrics.update(loop.clock.figures())
    speed = OmegaConf.to_object(cfg.speed)
    if speed.wanted(cfg.limit):
        metrics.update(measure_detector_speed(stages.detector, loop.predict, speed, cfg.seed, stages.backend.config.name))
    timings = {"pipeline_s": loop.clock.pipeline_s, "frames": float(len(frames))}
    return metrics, timings, frames


def limited_samples(dataset: Dataset, limit: int | None) -> Iterator[Sample]:
    """The dataset's samples, its first `limit` only where given (a dataset that makes its data makes only those)."""
    if limit:
        dataset.take(limit)
        return itertools.islice(iter(dataset), limit)
    return iter(dataset)


def fit_samples(detector: Detector, train: Dataset, name: str) -> list[Sample]:
    """The training samples the detector fits on: the split's first fit_count() ones (all where None), said on stderr."""
    count = detector.fit_count()
    if count:
        train.take(count)
    samples = list(itertools.islice(train, count) if count else train)
    print(f"benchbench: fitting {name} on {len(samples)} samples of the {train.config.split!r} split"
          + (f" (its first {count} at most)" if count else ""), file=sys.stderr)
    return samples


def make_predict(detector: Detector, backend: Backend) -> ImagePredictor:
    """uint8 N×H×W×3 crops -> N×3×2 points: through the backend's image path for learned detectors."""
    if not isinstance(detector, LearnedDetector):
        return ImagePredictor(np.asarray, detector.predict)
    return backend.prepare_images(detector)


def corrupt_all(samples: Iterable[Sample], stages: Stages, severity: int, seed: int, world: WorldTime) -> Iterator[Sample]:
    """Each sample with the run's corruption applied (checked against its contract), its rng derived from the run seed
    and its index; the time it takes counts as the world's."""
    for index, sample in enumerate(samples):
        rng = np.random.default_rng([seed, index])
        with world.counting():
            result = stages.corruption(sample.image, severity, rng, sample.keypoints)
            check_corrupted(sample.image, sample.keypoints, result, f"{stages.names['corruption']} on {sample.meta.source}")
        image, keypoints = result
        yield Sample(image=image, keypoints=keypoints, meta=sample.meta)


def frame_metrics(frames: pd.DataFrame) -> dict[str, float]:
    """Accuracy of the tracked points against ground truth, and sequence metrics where there are sequences."""
    metrics: dict[str, float] = {}
    labelled = frames[frames["gt_P_w_x"].notna()]
    if len(labelled):
        metrics.update(point_metrics(frame_points(labelled, "pred"), frame_points(labelled, "gt"), labelled["mm_per_px"].to_numpy()))
        cropped = labelled[labelled["roi_w"] > 0]
        if len(cropped):
            boxes = cropped[list(ROI_COLUMNS)].to_numpy()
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


def measure_detector_speed(detector: Detector, predict: Callable[[np.ndarray], np.ndarray], speed: SpeedConfig, seed: int,
                           backend: str) -> dict[str, float]:
    """Latency and throughput of the detector on this run's backend, with a progress bar naming what is measured."""
    size = detector.input_size or (CROP_SIZE, CROP_SIZE)
    example = np.random.default_rng(seed).integers(0, 256, (1, size[1], size[0], 3), dtype=np.uint8)
    label = f"speed on {backend}: latency at batch 1, throughput at batch {speed.batch} (at most {speed.budget_s:g} s each)"
    return measure_speed(predict, example, warmup=speed.warmup, repeats=speed.repeats, batch=speed.batch,
                         budget_s=speed.budget_s, label=label)
