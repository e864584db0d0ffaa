"""The classical baseline on drawn wheel–rail RoIs: a dark wheel with its flange above a bright rail head."""

from __future__ import annotations

import numpy as np
import pytest
from support.drawn_rois import sequence, stills

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Sample, SampleMeta
from benchbench.metrics.bins import x_errors
from benchbench_plugins.detectors.frame_track import FrameTrack
from benchbench_plugins.detectors.template_line import TemplateLineDetector


@pytest.fixture(scope="module")
def fitted() -> TemplateLineDetector:
    detector = build_plugin("detector", {"name": "template_line"})
    assert isinstance(detector, TemplateLineDetector)
    detector.fit(stills(40, seed=1))
    return detector


def test_stills_points_are_found_to_about_a_pixel(fitted: TemplateLineDetector) -> None:
    test = stills(30, seed=2)
    pred = fitted.predict(np.stack([s.image for s in test]))
    assert pred.shape == (30, 3, 2) and pred.dtype == np.float32
    errors = x_errors(pred, np.stack([s.keypoints for s in test]))
    assert np.mean(errors < 1.5) >= 0.9, errors
    assert np.all(errors < 5.5), errors


def test_stills_are_detected_each_on_its_own(fitted: TemplateLineDetector) -> None:
    test = stills(6, seed=3)
    one_by_one = np.concatenate([fitted.predict(s.image[None]) for s in test])
    reversed_batch = fitted.predict(np.stack([s.image for s in test[::-1]]))[::-1]
    np.testing.assert_allclose(one_by_one, reversed_batch)


def test_a_sequence_is_followed_from_its_first_frame(fitted: TemplateLineDetector) -> None:
    frames = sequence(30, seed=4)
    fitted.begin_sequence(frames[:5])
    pred = fitted.predict(np.stack([s.image for s in frames]))
    errors = x_errors(pred, np.stack([s.keypoints for s in frames]))
    assert np.mean(errors < 1.5) >= 0.9, errors
    # the sequence's track holds its first frame's points and follows the last frame's
    assert fitted.track is not None
    np.testing.assert_allclose(fitted.track.previous, pred[-1])
    # A still afterwards is not searched near the sequence's points.
    fitted.begin_sequence(stills(1, seed=5))
    assert fitted.sequence is None and fitted.track is None


def test_a_track_looks_near_the_last_places_within_its_drift_of_the_first() -> None:
    first = np.array([[100.0, 80.0], [90.0, 150.0], [160.0, 150.0]])
    track = FrameTrack(first.copy(), first.copy(), max_drift_px=10)
    bias = np.zeros((3, 2))
    moved = first + [[4.0, -2.0], [30.0, 0.0], [0.0, 0.0]]
    moved[2] = np.nan  # P_r2 lost on this frame
    track.follow(moved)
    np.testing.assert_allclose(track.expected(0, bias), [104.0, 78.0])
    np.testing.assert_allclose(track.expected(1, bias), [100.0, 150.0])  # 30 px away, held at 10 from the first
    np.testing.assert_allclose(track.expected(2, bias), first[2])  # a lost point keeps its last place
    np.testing.assert_allclose(track.expected(0, np.full((3, 2), 1.0)), [105.0, 79.0])
    assert FrameTrack(np.full((3, 2), np.nan), first, 10).expected(0, bias) is None


def test_tracking_ignores_a_second_rail_outside_its_window(fitted: TemplateLineDetector) -> None:
    """A bright band beside the rail (a switch rail) lies outside the search windows of a followed sequence."""
    frames = sequence(12, seed=6)
    for frame in frames:
        frame.image[:, 225:245] = 210
    fitted.begin_sequence(frames[:1])
    pred = fitted.predict(np.stack([s.image for s in frames]))
    errors = x_errors(pred, np.stack([s.keypoints for s in frames]))
    assert np.all(errors < 5.5), errors


def test_unlabelled_sequence_is_located_with_the_still_template(fitted: TemplateLineDetector) -> None:
    frames = [Sample(s.image, None, s.meta) for s in sequence(10, seed=7)]
    truth = np.stack([s.keypoints for s in sequence(10, seed=7)])
    fitted.begin_sequence(frames[:1])
    errors = x_errors(fitted.predict(np.stack([s.image for s in frames])), truth)
    assert np.mean(errors < 5.5) >= 0.9, errors


def test_full_frames_are_cropped_by_their_roi_box_for_fit() -> None:
    rng = np.random.default_rng(8)
    samples = []
    for i, crop in enumerate(stills(12, seed=9)):
        frame = rng.integers(0, 255, (540, 960, 3), dtype=np.uint8)
        x, y = 300 + 10 * i, 200
        frame[y : y + 256, x : x + 256] = crop.image
        meta = SampleMeta(source=f"full{i}", mm_per_px=0.78, roi_box=(x, y, 256, 256))
        samples.append(Sample(frame, crop.keypoints + np.float32([x, y]), meta))
    detector = build_plugin("detector", {"name": "template_line"})
    detector.fit(samples)
    test = stills(10, seed=10)
    errors = x_errors(detector.predict(np.stack([s.image for s in test])), np.stack([s.keypoints for s in test]))
    assert np.mean(errors < 5.5) >= 0.9, errors


def test_predict_before_calibration_says_what_to_do() -> None:
    detector = build_plugin("detector", {"name": "template_line"})
    with pytest.raises(RuntimeError, match="fit"):
        detector.predict(np.zeros((1, 256, 256, 3), np.uint8))
    assert detector.complexity() == {}
