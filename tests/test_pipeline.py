"""The per-frame pipeline: the two-stage loop against the one-stage one, its figures, and RoI reads of I420 frames."""

from __future__ import annotations

import itertools
import threading
import time
from typing import Iterator

import cv2
import numpy as np
import pandas as pd
import pytest

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Detector, PluginConfig, Sample, SampleMeta
from benchbench.core.images import I420Frame
from benchbench.core.images import crop_image
from benchbench.run.pipeline import PIPELINE_STAGES, Loop, WorldTime
from benchbench.run.runner import make_predict
from support.tiny_detectors import sketches, tiny_detector


def loop_of(detector: Detector, threaded: bool, roi: dict | None = None, **options: object) -> Loop:
    """A Loop with a fresh RoI locator and rule-engine tracker around `detector`, as a run builds it."""
    return Loop(roi=build_plugin("roi", roi or {"name": "ground_truth"}), detector=detector,
                tracker=build_plugin("tracker", {"name": "rule_engine"}),
                predict=make_predict(detector, build_plugin("backend", {"name": "onnxruntime", "threads": 1})),
                threaded=threaded, **options)


def test_two_stage_loop_gives_the_rows_of_the_one_stage_loop() -> None:
    # a rendered sequence (full frames: RoI calibration and crop, a detector calibrating on its first crops, the
    # rule engine's state from frame to frame), then drawn RoI stills in batches that do not divide them
    sequence = build_plugin("dataset", {"name": "synthetic_sequences", "sequence": "Italy_switch", "frames_limit": 16})
    stills = [Sample(image=image, keypoints=None, meta=SampleMeta(source=f"still {index}", mm_per_px=0.8))
              for index, image in enumerate(sketches(7, seed=3))]
    readers: set[str] = set()

    def samples() -> Iterator[Sample]:
        for sample in itertools.chain(sequence, stills):
            readers.add(threading.current_thread().name)
            yield sample

    tables = {}
    for threaded in (False, True):
        readers.clear()
        detector = build_plugin("detector", {"name": "template_line"})
        loop = loop_of(detector, threaded, batch_size=3)
        tables[threaded] = pd.DataFrame(loop.run(samples()))
        assert readers == {"benchbench-reader" if threaded else threading.current_thread().name}
        assert loop.clock.frames == 23
    pd.testing.assert_frame_equal(tables[True], tables[False])
    table = tables[True]
    assert table["frame"].tolist()[:16] == list(range(16)) and (table["roi_w"][:16] == 256).all()
    assert (table["roi_w"][16:] == 0).all()  # the stills are RoI crops already
    assert not any(thread.name == "benchbench-reader" for thread in threading.enumerate())


def test_a_reading_error_reaches_the_caller_and_stops_the_reader() -> None:
    def samples() -> Iterator[Sample]:
        for index, image in enumerate(sketches(3, seed=1)):
            yield Sample(image=image, keypoints=None, meta=SampleMeta(source=f"still {index}", mm_per_px=0.8))
        raise OSError("the camera went away")

    loop = loop_of(tiny_detector(seed=2), threaded=True)
    with pytest.raises(OSError, match="the camera went away"):
        loop.run(samples())
    assert loop.clock.frames == 3
    assert not any(thread.name == "benchbench-reader" for thread in threading.enumerate())


@pytest.mark.parametrize("threaded", [False, True])
def test_full_frames_run_through_every_stage_and_the_figures_add_up(threaded: bool) -> None:
    frames = []
    for index, roi in enumerate(sketches(12, seed=31)):
        frame = np.full((480, 640, 3), 90, np.uint8)
        frame[100:356, 200:456] = roi
        meta = SampleMeta(source=f"frame {index}", mm_per_px=0.78, sequence="drawn", frame=index, time_s=index / 30.0,
                          fps=30.0, roi_box=(200, 100, 256, 256))
        frames.append(Sample(image=frame, keypoints=None, meta=meta))
    loop = loop_of(tiny_detector(seed=16), threaded)
    loop.warm_up(2)
    rows = loop.run(frames)
    assert len(rows) == 12 and loop.clock.frames == 12 and {row["roi_x"] for row in rows} == {200}
    figures = loop.clock.figures()
    assert set(figures) == {"pipeline_fps", "pipeline_latency_ms", *(f"pipeline_ms.{stage}" for stage in PIPELINE_STAGES)}
    assert all(figures[f"pipeline_ms.{stage}"] >= 0 for stage in PIPELINE_STAGES)
    assert figures["pipeline_ms.infer"] > figures["pipeline_ms.crop"] and figures["pipeline_ms.preprocess"] > 0
    frame_ms = 1000.0 / figures["pipeline_fps"]
    detecting = sum(figures[f"pipeline_ms.{stage}"] for stage in ("preprocess", "infer", "track"))
    assert detecting <= frame_ms
    if not threaded:  # one after the other, the stages make up the frame time but for the loop's own bookkeeping
        assert sum(figures[f"pipeline_ms.{stage}"] for stage in PIPELINE_STAGES) <= frame_ms
    assert len(loop.clock.latencies) == 12 and min(loop.clock.latencies) > 0


class Blank(Detector):
    """Points at the image centre, at no cost."""

    def predict(self, images: np.ndarray) -> np.ndarray:
        return np.full((len(images), 3, 2), 128.0, np.float32)


def test_the_worlds_time_is_left_out_of_the_figures() -> None:
    world = WorldTime()
    images = sketches(6, seed=5)

    def corrupted() -> Iterator[Sample]:
        for index, image in enumerate(images):
            with world.counting():  # a corruption that takes 40 ms a frame
                time.sleep(0.04)
            yield Sample(image=image, keypoints=None, meta=SampleMeta(source=f"still {index}", mm_per_px=0.8))

    for threaded in (False, True):
        loop = loop_of(Blank(PluginConfig(name="blank")), threaded)
        assert len(loop.run(corrupted(), world)) == 6
        figures = loop.clock.figures()
        assert loop.clock.pipeline_s < 0.1 and figures["pipeline_ms.read"] < 20
        assert figures["pipeline_latency_ms"] < 20


@pytest.mark.parametrize("box", [(832, 412, 256, 256), (0, 0, 2, 2), (1918, 1078, 2, 2), (2, 4, 6, 10), (100, 200, 258, 130)])
def test_an_i420_box_converts_to_the_box_of_the_whole_frame(box: tuple[int, int, int, int]) -> None:
    rgb = np.random.default_rng(7).integers(0, 256, (1080, 1920, 3), dtype=np.uint8)
    frame = I420Frame(cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV_I420))
    assert frame.shape == (1080, 1920, 3)
    x, y, w, h = box
    region = crop_image(frame, box)
    assert region.shape == (h, w, 3) and np.array_equal(region, frame.rgb()[y : y + h, x : x + w])


def test_an_i420_box_must_be_even_and_inside() -> None:
    frame = I420Frame(np.zeros((1620, 1920), np.uint8))
    for box in [(1, 0, 4, 4), (0, 0, 3, 4), (1918, 0, 4, 4)]:
        with pytest.raises(ValueError, match="even"):
            frame.region(box)
    with pytest.raises(ValueError, match="I420"):
        I420Frame(np.zeros((1081, 1920), np.uint8))
