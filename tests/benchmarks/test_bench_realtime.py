"""Real time on this machine's CPU cores: LightPointNet per backend at batch 1, and end to end, in one run.

Printed, as ratios of figures measured here:
- end to end (read frame, crop the RoI, preprocess, infer + decode, track) on the best backend through
  the runner's own pipeline (benchbench.run.pipeline.Loop, two-stage as a run goes, and one-stage),
  against the camera's 30 fps (the bar: 100 FPS) and against the same run's PyTorch eager
  fp32 end to end, with the latency of one frame (from the start of its read to its tracked point)
  beside each rate, since reading frame t+1 while frame t is inferred lengthens the one as it may
  raise the other;
- end to end on the best backend with the patch refiner on ONNX Runtime at the detector's precision,
  against the same backend without it (the bar: 0.85);
- end to end on the best backend with each frame-aware tracker (frame_flow, frame_anchor), which registers each RoI against its key
  frame, against the same backend with tracker none (the bar: 0.75), and the track stage's ms per frame;
- ONNX Runtime fp32 at least 1.3× PyTorch eager fp32 (batch-1 latency).
Load from elsewhere on a shared machine only ever adds time, so the fastest round is the least
disturbed measure of what a backend costs: it picks the best backend (fastest of 40 batch-1 rounds,
the medians printed beside) and gives each end-to-end figure (fastest of 3 runs of 120 frames).
A ratio's two pipelines run in turns (plain, variant, plain, ...): a machine whose speed changes
during the run (other load, its clocks) moved the plain pipeline between 148 and 261 FPS within one
run of this file, and a plain figure measured minutes before its variant carried that into the ratio.
Every backend runs its image path, as the runner does: uint8 crops in, the normalisation in its graph.
Frames come from a simulated camera: 1920×1080 frames held as raw I420 buffers (what a machine vision
camera delivers), of which the pipeline converts only the RoI to RGB, so reading costs what a camera
read costs and no video decoding (10–20 ms per 1080p frame here) hides the detector's speed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Iterator

import cv2
import numpy as np
import pytest

from benchbench.core.config import build_plugin
from benchbench.core.contracts import ImagePredictor, LearnedDetector, Refiner, Sample, SampleMeta
from benchbench.core.images import I420Frame
from benchbench.run.pipeline import Loop

from support.image_predictors import Prepared, image_predictors
from support.tiny_detectors import lightpointnet_detector, sketches  # noqa: E402

CAMERA_FPS = 30.0
BAR_FPS = 100.0
REFINER_BAR = 0.85
"""End to end with the refiner at least this share of the rate without it."""
FRAME_TRACKERS = ("frame_flow", "frame_anchor")
"""The trackers that see the frames."""
FRAME_TRACKER_BAR = 0.75
"""End to end with a tracker that sees the frames at least this share of the rate with tracker none."""
FRAME_SIZE = (1920, 1080)
BOX = (832, 412, 256, 256)
PIPELINE_FRAMES = 120
BACKENDS: dict[str, dict[str, object]] = {
    "pytorch fp32": {"name": "pytorch"},
    "pytorch fp32 channels_last": {"name": "pytorch", "channels_last": True},
    "pytorch bf16 channels_last": {"name": "pytorch", "precision": "bf16", "channels_last": True},
    "onnxruntime fp32 as exported": {"name": "onnxruntime", "threads": 2, "deconv_as_conv": False},
    "onnxruntime fp32": {"name": "onnxruntime", "threads": 2},
    "onnxruntime int8": {"name": "onnxruntime", "threads": 2, "precision": "int8"},
}
"""The variants measured (onnxruntime's default exports transposed convs as phase convs, deconv_as_conv);
thread counts as the machine has cores (2)."""

MEDIAN_S: dict[str, float] = {}
"""Median seconds per call of each latency benchmark of this run, for the ratios at the end."""
FASTEST_S: dict[str, float] = {}
"""Fastest round's seconds per call of each latency benchmark of this run."""
END_TO_END: dict[str, dict[str, float]] = {}
"""The pipeline's figures of each end-to-end measurement of this run, by backend and pipeline."""
BEST: list[str] = []
"""The backend of the fastest batch-1 latency of this run."""


@pytest.fixture(scope="module")
def detector(tmp_path_factory: pytest.TempPathFactory):
    """LightPointNet (random weights: speed does not depend on them), exports cached per test run."""
    folder = tmp_path_factory.mktemp("realtime")
    mp = pytest.MonkeyPatch()
    mp.setenv("BENCHBENCH_CACHE", str(folder / "cache"))
    yield lightpointnet_detector(folder)
    mp.undo()


@pytest.fixture(scope="module")
def predictors(detector, labelme_root: Path) -> Prepared:
    """Every backend variant's image path this CPU runs, prepared once (int8 calibrated on the LabelMe training
    images); the best backend is picked among them."""
    return image_predictors(detector, BACKENDS, labelme_root)


class Camera:
    """1080p frames with the RoI drawn at BOX, kept as raw I420 buffers, delivered as one sequence at 30 fps."""

    def __init__(self, count: int = 8, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        width, height = FRAME_SIZE
        x, y, w, h = BOX
        self.buffers = []
        for roi in sketches(count, seed):
            background = cv2.resize(rng.integers(40, 200, (height // 16, width // 16, 3), dtype=np.uint8),
                                    FRAME_SIZE, interpolation=cv2.INTER_LINEAR)
            background[y : y + h, x : x + w] = roi
            self.buffers.append(cv2.cvtColor(background, cv2.COLOR_RGB2YUV_I420))

    def samples(self, count: int) -> Iterator[Sample]:
        """`count` frames as they arrive, the RoI box in their meta (as a calibrated camera's sequence gives it)."""
        for index in range(count):
            meta = SampleMeta(source=f"camera:{index}", mm_per_px=0.78, sequence="camera", frame=index,
                              time_s=index / CAMERA_FPS, fps=CAMERA_FPS, roi_box=BOX)
            yield Sample(image=I420Frame(self.buffers[index % len(self.buffers)]), keypoints=None, meta=meta)


def end_to_end(detector: LearnedDetector, predict: ImagePredictor, camera: Camera, threaded: bool,
               refiner: Refiner | None = None, tracker: str = "rule_engine") -> dict[str, float]:
    """The pipeline's figures for PIPELINE_FRAMES camera frames (ground-truth RoI, the tracker named), as a run
    measures them."""
    loop = Loop(roi=build_plugin("roi", {"name": "ground_truth"}), detector=detector,
                tracker=build_plugin("tracker", {"name": tracker}), predict=predict, threaded=threaded,
                refiner=refiner)
    loop.warm_up(5)
    loop.run(camera.samples(PIPELINE_FRAMES))
    return loop.clock.figures()


def fastest_run(runs: list[dict[str, float]]) -> dict[str, float]:
    """The run of the highest pipeline_fps among a few: load from elsewhere only ever slows a run down."""
    return max(runs, key=lambda figures: figures["pipeline_fps"])


def paired_runs(benchmark, plain: Callable[[], dict[str, float]], variant: Callable[[], dict[str, float]],
                rounds: int = 3) -> tuple[dict[str, float], dict[str, float]] | None:
    """The fastest of `rounds` runs each of a pipeline and its variant, run in turns (plain, variant, plain, ...), so
    that a change of the machine's speed during the measurement (other load, clocks) reaches both alike; None where
    benchmarks are disabled."""
    plains: list[dict[str, float]] = []
    variants: list[dict[str, float]] = []
    benchmark.pedantic(lambda: (plains.append(plain()), variants.append(variant())), rounds=rounds, iterations=1,
                       warmup_rounds=0)
    if benchmark.stats is None:
        return None
    return fastest_run(plains), fastest_run(variants)


@pytest.mark.parametrize("label", list(BACKENDS))
def test_lightpointnet_latency_batch1(benchmark, label: str, detector, predictors) -> None:
    predict = predictors.get_or_skip(label)
    crops = sketches(1, seed=3)
    benchmark.pedantic(predict, args=(crops,), rounds=40, iterations=1, warmup_rounds=5)
    if benchmark.stats is None:
        pytest.skip("benchmarks are disabled")
    MEDIAN_S[label] = benchmark.stats.stats.median
    FASTEST_S[label] = benchmark.stats.stats.min
    print(f"\nLightPointNet {label}: {MEDIAN_S[label] * 1000:.2f} ms per frame (batch 1, median), "
          f"{predict.threads} threads")


def test_lightpointnet_end_to_end_on_the_best_backend(benchmark, detector, predictors) -> None:
    measured = {label: FASTEST_S[label] for label in BACKENDS if label in FASTEST_S}
    if not measured or "pytorch fp32" not in measured:
        pytest.skip("run with the latency benchmarks, which pick the best backend")
    best = min(measured, key=measured.get)
    camera = Camera()
    runs: list[dict[str, float]] = []
    benchmark.pedantic(lambda: runs.append(end_to_end(detector, predictors[best], camera, threaded=True)),
                       rounds=3, iterations=1, warmup_rounds=0)
    if benchmark.stats is None:
        pytest.skip("benchmarks are disabled")
    BEST.append(best)
    END_TO_END[f"{best}, two-stage"] = fastest_run(runs)
    END_TO_END[f"{best}, one-stage"] = fastest_run([end_to_end(detector, predictors[best], camera, False) for _ in range(3)])
    END_TO_END["pytorch fp32, two-stage"] = fastest_run(
        [end_to_end(detector, predictors["pytorch fp32"], camera, True) for _ in range(3)])
    for label, figures in END_TO_END.items():
        breakdown = ", ".join(f"{key.split('.')[1]} {value:.2f}" for key, value in figures.items()
                              if key.startswith("pipeline_ms."))
        print(f"\nLightPointNet end to end on {label}: {figures['pipeline_fps']:.1f} FPS, latency "
              f"{figures['pipeline_latency_ms']:.1f} ms; mean ms per frame: {breakdown}")


def test_end_to_end_with_the_refiner_on_the_best_backend(benchmark, detector, predictors, labelme_root: Path) -> None:
    if not BEST:
        pytest.skip("run with the end-to-end benchmark, which picks the best backend")
    precision = "int8" if "int8" in BEST[0] else "fp32"
    refiner = build_plugin("refiner", {
        "name": "patch", "runtime": "onnxruntime", "precision": precision,
        "calibration": {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 4}})
    camera = Camera()
    measured = paired_runs(benchmark, lambda: end_to_end(detector, predictors[BEST[0]], camera, True),
                           lambda: end_to_end(detector, predictors[BEST[0]], camera, True, refiner))
    if measured is None:
        pytest.skip("benchmarks are disabled")
    plain, figures = measured
    END_TO_END[f"{BEST[0]}, two-stage, refiner=none"] = plain
    END_TO_END[f"{BEST[0]}, two-stage, refiner=patch {precision}"] = figures
    print(f"\nLightPointNet + refiner=patch ({precision}) end to end on {BEST[0]}: {figures['pipeline_fps']:.1f} FPS, "
          f"latency {figures['pipeline_latency_ms']:.1f} ms; in turns with refiner=none {plain['pipeline_fps']:.1f} FPS")


@pytest.mark.parametrize("tracker", FRAME_TRACKERS)
def test_end_to_end_with_a_frame_tracker_on_the_best_backend(benchmark, detector, predictors, tracker) -> None:
    if not BEST:
        pytest.skip("run with the end-to-end benchmark, which picks the best backend")
    camera = Camera()
    measured = paired_runs(benchmark, lambda: end_to_end(detector, predictors[BEST[0]], camera, True, tracker="none"),
                           lambda: end_to_end(detector, predictors[BEST[0]], camera, True, tracker=tracker))
    if measured is None:
        pytest.skip("benchmarks are disabled")
    plain, figures = measured
    END_TO_END[f"{BEST[0]}, two-stage, tracker=none beside {tracker}"] = plain
    END_TO_END[f"{BEST[0]}, two-stage, tracker={tracker}"] = figures
    print(f"\nLightPointNet + tracker={tracker} end to end on {BEST[0]}: {figures['pipeline_fps']:.1f} FPS "
          f"(track {figures['pipeline_ms.track']:.2f} ms per frame), with tracker=none {plain['pipeline_fps']:.1f} FPS "
          f"(track {plain['pipeline_ms.track']:.2f} ms)")


def test_real_time_ratios() -> None:
    needed = ("pytorch fp32", "onnxruntime fp32")
    if any(label not in MEDIAN_S for label in needed) or not BEST:
        pytest.skip("run the whole file: the ratios compare benchmarks of one run")
    ort_speedup = FASTEST_S["pytorch fp32"] / FASTEST_S["onnxruntime fp32"]
    lines = [f"  {label:32s} {seconds * 1000:7.2f} ms  {1 / seconds:7.1f} FPS  (fastest {FASTEST_S[label] * 1000:6.2f} ms)"
             for label, seconds in MEDIAN_S.items()]
    lines += [f"  end to end, {label:30s} {figures['pipeline_fps']:7.1f} FPS  latency {figures['pipeline_latency_ms']:6.1f} ms"
              for label, figures in END_TO_END.items()]
    print("\nLightPointNet on this CPU (one run; batch 1: medians, end to end: fastest of 3 runs):\n" + "\n".join(lines))
    best = f"{BEST[0]}, two-stage"
    fps = END_TO_END[best]["pipeline_fps"]
    print(f"  end to end on {best} / camera rate: {fps / CAMERA_FPS:.2f} (bar {BAR_FPS / CAMERA_FPS:.2f}, "
          f"i.e. {BAR_FPS:.0f} FPS)")
    print(f"  end to end on {best} / PyTorch eager fp32 end to end: "
          f"{fps / END_TO_END['pytorch fp32, two-stage']['pipeline_fps']:.2f}")
    refined = [label for label in END_TO_END if "refiner=patch" in label]
    unrefined = END_TO_END.get(f"{best}, refiner=none")
    if refined and unrefined:
        print(f"  end to end on {refined[0]} / without the refiner, in turns: "
              f"{END_TO_END[refined[0]]['pipeline_fps'] / unrefined['pipeline_fps']:.2f} (bar {REFINER_BAR:.2f})")
    for name in FRAME_TRACKERS:
        flow = END_TO_END.get(f"{BEST[0]}, two-stage, tracker={name}")
        none = END_TO_END.get(f"{BEST[0]}, two-stage, tracker=none beside {name}")
        if flow and none:
            print(f"  end to end with tracker={name} / with tracker=none: {flow['pipeline_fps'] / none['pipeline_fps']:.2f} "
                  f"(bar {FRAME_TRACKER_BAR:.2f}; track stage {flow['pipeline_ms.track']:.2f} against "
                  f"{none['pipeline_ms.track']:.2f} ms per frame)")
    print(f"  onnxruntime fp32 / pytorch eager fp32 speed, fastest rounds: {ort_speedup:.2f} (bar 1.3; "
          f"medians {MEDIAN_S['pytorch fp32'] / MEDIAN_S['onnxruntime fp32']:.2f})")
    # The end-to-end rates are reported, not asserted: against the fixed camera rate they would be timed
    # assertions that any busy machine fails. The backend ratio is measured within one run.
    assert ort_speedup >= 1.3
