"""The per-frame pipeline of a run, timed per stage: read → crop → preprocess → infer → track.

One implementation for the runner and the speed benchmark. Its two halves — reading (the samples,
with the world's corruption), the RoI calibration and crop; then detecting (preprocess, the
backend) and tracking — run one after the other, or (`threaded`) in two threads, the reader
`read_ahead` frames ahead, so that frame t+1 is read and cropped while frame t is detected. Either
way each plugin is called from one thread only and frames reach the detector and the tracker in
their order, so the rows are the same; OpenCV, numpy and the backends release the GIL while they work.

Stills go to the detector in batches of `batch_size`, each still calibrating the RoI and resetting
the tracker on its own; the frames of a sequence go one at a time, as a camera delivers them.

Figures (StageClock.figures): pipeline_fps, frames per second of pipeline time — the detecting
half's stages plus its waits for frames, less the world's time (corruption stands for the world);
pipeline_ms.<stage>, mean ms per frame of each stage (one after the other they add up to
1000 / pipeline_fps but for the loop's bookkeeping; threaded, reading and cropping overlap the
rest); pipeline_latency_ms, the median ms from the start of a frame's read to its tracked point,
which reading ahead lengthens as it raises the rate (a frame is read while the one before it is
detected).
"""

from __future__ import annotations

import itertools
import queue
import threading
import time
from contextlib import closing, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Generator, Iterable, Iterator, Mapping, TypeVar

import numpy as np
import pandas as pd

from benchbench.core.camera import FPS
from benchbench.core.contracts import (
    Box,
    Calibration,
    Detector,
    ImagePredictor,
    LearnedDetector,
    Refiner,
    RoiLocator,
    Sample,
    Tracker,
    TrackStep,
)
from benchbench.core.crop import crop_sample
from benchbench.core.frames import frame_points, frame_row
from benchbench.data.values import name_problem
from benchbench.visual.tracked import write_tracked_video
from benchbench.run.contracts_check import ContractViolation, check_step, checked_points

PIPELINE_STAGES: tuple[str, ...] = ("read", "crop", "preprocess", "infer", "track")
T = TypeVar("T")


class WorldTime:
    """Seconds spent standing for the world while samples are read (the corruptions), which the pipeline leaves out."""

    def __init__(self) -> None:
        self.seconds = 0.0

    @contextmanager
    def counting(self) -> Iterator[None]:
        """Count the time spent in this block as the world's."""
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds += time.perf_counter() - start


@dataclass
class Frame:
    """One frame between the two halves: its crop (the sample itself where it needs none), and what reading it cost."""

    sample: Sample
    captured: float
    """time.perf_counter() when its read began."""
    read_s: float
    world_s: float
    box: Box | None = None
    crop_s: float = 0.0
    group: int = 0
    """Consecutive frames of one sequence, or a run of stills, share a group."""
    head: list[Sample] | None = None
    """On the first frame of a sequence: the crops of its calibration frames, for detector.begin_sequence."""


@dataclass
class StageClock:
    """What a pipeline's frames cost: seconds per stage, the detecting half's waits for frames, each frame's latency."""

    seconds: dict[str, float] = field(default_factory=lambda: dict.fromkeys(PIPELINE_STAGES, 0.0))
    waiting: float = 0.0
    frames: int = 0
    latencies: list[float] = field(default_factory=list)

    @contextmanager
    def timing(self, stage: str) -> Iterator[None]:
        """Add the time spent in this block to a stage."""
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[stage] += time.perf_counter() - start

    def arrived(self, frame: Frame, waited: float) -> None:
        """A frame reached the detecting half after `waited` seconds (its read and crop, where they ran inline)."""
        self.seconds["read"] += frame.read_s
        self.seconds["crop"] += frame.crop_s
        self.waiting += max(0.0, waited - frame.world_s)
        self.frames += 1

    def tracked(self, frame: Frame) -> None:
        """A frame's tracked point is out: its latency since its read began, less the world's time."""
        self.latencies.append(time.perf_counter() - frame.captured - frame.world_s)

    @property
    def pipeline_s(self) -> float:
        """Seconds of pipeline time: the detecting half's stages and its waits for frames."""
        return self.waiting + sum(self.seconds[stage] for stage in ("preprocess", "infer", "track"))

    def figures(self) -> dict[str, float]:
        """pipeline_fps, pipeline_ms.<stage> and pipeline_latency_ms (NaN without frames)."""
        if not self.frames or self.pipeline_s <= 0:
            return {"pipeline_fps": float("nan"), "pipeline_latency_ms": float("nan"),
                    **{f"pipeline_ms.{stage}": float("nan") for stage in PIPELINE_STAGES}}
        figures = {"pipeline_fps": self.frames / self.pipeline_s,
                   "pipeline_latency_ms": float(np.median(self.latencies)) * 1000.0}
        figures.update({f"pipeline_ms.{stage}": seconds * 1000.0 / self.frames for stage, seconds in self.seconds.items()})
        return figures


@dataclass
class Loop:
    """The per-frame loop of a run: RoI crop, detection (stills in batches), tracking, timing, optional video."""

    roi: RoiLocator
    detector: Detector
    tracker: Tracker
    predict: ImagePredictor
    batch_size: int = 1
    refiner: Refiner | None = None
    """Moves the detector's points on the same crops before tracking (its time counts as the infer stage's)."""
    threaded: bool = True
    """Read and crop the next frames in a thread of their own while the current one is detected."""
    read_ahead: int = 1
    """Frames the reading half runs ahead (threaded): 1 reads and crops frame t+1 while frame t is detected."""
    names: Mapping[str, str] = field(default_factory=dict)
    """How violation messages name the plugins, by axis (default: the axis and the plugin's name)."""
    video_dir: Path | None = None
    clock: StageClock = field(default_factory=StageClock)

    def run(self, samples: Iterable[Sample], world: WorldTime | None = None,
            progress: Callable[[int], object] | None = None) -> list[dict[str, Any]]:
        """The rows of every sample, in order; `world` counts the time the samples' source spends as the world."""
        frames = self.read(samples, world or WorldTime())
        source = prefetched(frames, self.read_ahead) if self.threaded else frames
        rows: list[dict[str, Any]] = []
        with closing(source):
            for _, group in itertools.groupby(self.arrivals(source), key=lambda frame: frame.group):
                rows.extend(self.detect_group(group, progress))
        return rows

    def warm_up(self, calls: int) -> None:
        """Untimed predictor calls on blank crops, `calls` at batch 1 and one at batch_size, so that a backend's
        first calls at a batch shape (allocation, kernel choice) stay out of the figures."""
        size = self.detector.input_size
        if not isinstance(self.detector, LearnedDetector) or size is None:
            return
        for batch, repeats in [(1, calls)] + ([(self.batch_size, 1)] if self.batch_size > 1 else []):
            blank = np.zeros((batch, size[1], size[0], 3), np.uint8)
            for _ in range(repeats):
                self.predict(blank)

    def who(self, axis: str) -> str:
        """The name of a stage's plugin in violation messages."""
        return self.names.get(axis) or f"{axis} {getattr(self, axis).config.name!r}"

    # --- the reading half --------------------------------------------------------------------

    def needs_crop(self, sample: Sample) -> bool:
        """Whether a sample is a full frame the RoI stage must crop to the detector's input size."""
        size = self.detector.input_size
        return size is not None and sample.image.shape[:2] != tuple(size)[::-1]

    def read(self, samples: Iterable[Sample], world: WorldTime) -> Generator[Frame, None, None]:
        """Every sample read, its RoI calibrated (each still; a sequence on its first frames) and cropped, in order."""
        reads = timed_reads(samples, world)
        for group, (sequence, frames) in enumerate(itertools.groupby(reads, key=lambda frame: frame.sample.meta.sequence)):
            if sequence is None:
                for frame in frames:
                    yield self.cropped(frame, group, self.needs_crop(frame.sample), calibrate=True)
                continue
            head = list(itertools.islice(frames, max(1, int(self.roi.config.calibration_frames))))
            needs_crop = self.needs_crop(head[0].sample)
            start = time.perf_counter()
            if needs_crop:
                self.roi.calibrate([frame.sample for frame in head])
            calibrated = time.perf_counter() - start
            head = [self.cropped(frame, group, needs_crop) for frame in head]
            head[0].crop_s += calibrated
            head[0].head = [frame.sample for frame in head]
            yield from head
            for frame in frames:
                yield self.cropped(frame, group, needs_crop)

    def cropped(self, frame: Frame, group: int, needs_crop: bool, calibrate: bool = False) -> Frame:
        """A read frame with its RoI crop and box (the RoI calibrated on the frame itself first where `calibrate`)."""
        start = time.perf_counter()
        if needs_crop:
            if calibrate:
                self.roi.calibrate([frame.sample])
            frame.sample, frame.box = crop_sample(frame.sample, self.roi)
        frame.group = group
        frame.crop_s += time.perf_counter() - start
        return frame

    # --- the detecting half ------------------------------------------------------------------

    def arrivals(self, frames: Iterator[Frame]) -> Iterator[Frame]:
        """The frames as they reach the detecting half, with the time it waited for each counted."""
        while True:
            start = time.perf_counter()
            frame = next(frames, None)
            if frame is None:
                return
            self.clock.arrived(frame, time.perf_counter() - start)
            yield frame

    def detect_group(self, frames: Iterator[Frame], progress: Callable[[int], object] | None) -> list[dict[str, Any]]:
        """Rows of one group: a sequence frame by frame after its calibration, or stills in batches."""
        first = next(frames)
        sequence = first.head is not None
        if sequence:
            meta = first.sample.meta
            with self.clock.timing("track"):
                self.tracker.reset(Calibration(mm_per_px=meta.mm_per_px, fps=meta.fps or FPS))
            with self.clock.timing("infer"):
                self.detector.begin_sequence(first.head)
        stream = itertools.chain([first], frames)
        rows: list[dict[str, Any]] = []
        kept: list[np.ndarray] = []
        # a sequence's frames one at a time: a frame's tracked point does not wait for later frames
        while batch := list(itertools.islice(stream, 1 if sequence else self.batch_size)):
            rows.extend(self.detect_and_track(batch, reset_each=not sequence))
            if sequence and self.video_dir is not None:
                kept.extend(frame.sample.image for frame in batch)
            if progress is not None:
                progress(len(batch))
        if sequence and self.video_dir is not None:
            self.write_video(first.sample, kept, pd.DataFrame(rows))
        return rows

    def detect_and_track(self, frames: list[Frame], reset_each: bool) -> list[dict[str, Any]]:
        """Rows of one batch: the detector on all crops at once, then the tracker frame by frame."""
        with self.clock.timing("preprocess"):
            images = np.stack([frame.sample.image for frame in frames])
            inputs = self.predict.preprocess(images)
        with self.clock.timing("infer"):
            raw = checked_points(self.predict.infer(inputs), len(frames), self.who("detector"))
            if self.refiner is not None:
                raw = checked_points(self.refiner.refine(images, raw), len(frames), self.who("refiner"))
        rows = []
        for frame, points in zip(frames, raw):
            crop = frame.sample
            with self.clock.timing("track"):
                if reset_each:
                    self.tracker.reset(Calibration(mm_per_px=crop.meta.mm_per_px, fps=crop.meta.fps or FPS))
                step = check_step(self.track(points, crop), f"{self.who('tracker')} on {crop.meta.source}")
                rows.append(frame_row(crop, frame.box, points, step))
            self.clock.tracked(frame)
        return rows

    def track(self, points: np.ndarray, crop: Sample) -> TrackStep:
        """The tracker's step on a frame's detected points, with the frame itself where the tracker wants frames."""
        if self.tracker.wants_frames:
            return self.tracker.update(points, crop.meta.time_s, frame=crop.image)
        return self.tracker.update(points, crop.meta.time_s)

    def write_video(self, first: Sample, images: list[np.ndarray], rows: pd.DataFrame) -> Path:
        """The RoI video of one sequence with its tracked points drawn (like Fig. 12 of the paper)."""
        assert self.video_dir is not None
        # a dataset plugin's sequence name becomes a file name: one with a path in it would write outside the run
        problem = name_problem(first.meta.sequence, f"{self.names.get('dataset', 'dataset')} on {first.meta.source}: sequence")
        if problem:
            raise ContractViolation(problem)
        path = self.video_dir / f"{first.meta.sequence}.mp4"
        return write_tracked_video(images, frame_points(rows, "pred"), rows["verdict"].tolist(), path,
                                   fps=first.meta.fps or FPS, mm_per_px=first.meta.mm_per_px)


def timed_reads(samples: Iterable[Sample], world: WorldTime) -> Iterator[Frame]:
    """Each sample as a read Frame: when its read began, and its read seconds apart from the world's."""
    source = iter(samples)
    while True:
        captured = time.perf_counter()
        before = world.seconds
        sample = next(source, None)
        if sample is None:
            return
        world_s = world.seconds - before
        yield Frame(sample, captured, read_s=time.perf_counter() - captured - world_s, world_s=world_s)


_END = object()


def prefetched(source: Generator[T, None, None], ahead: int) -> Generator[T, None, None]:
    """`source`'s items in order, each produced by a thread of its own while the consumer works on the `ahead`
    items before it; the source's errors are raised here."""
    items: queue.Queue[tuple[Any, BaseException | None]] = queue.Queue()
    # a slot per item read ahead: the producer takes one before it reads, the consumer gives it back on taking the item
    slots = threading.Semaphore(max(1, ahead))
    stop = threading.Event()

    def produce() -> None:
        try:
            with closing(source):
                while True:
                    slots.acquire()
                    if stop.is_set():
                        return
                    item = next(source, _END)
                    items.put((item, None))
                    if item is _END:
                        return
        except BaseException as error:  # handed to the consumer, which raises it
            items.put((_END, error))

    thread = threading.Thread(target=produce, name="benchbench-reader", daemon=True)
    thread.start()
    try:
        while True:
            item, error = items.get()
            if error is not None:
                raise error
            if item is _END:
                return
            slots.release()
            yield item
    finally:
        stop.set()
        slots.release()  # wakes a producer waiting for a slot, which then sees the stop
        thread.join()
