"""The classical baseline on drawn wheel–rail RoIs: a dark wheel with its flange above a bright rail head."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from benchbench.config import build_plugin
from benchbench.contracts import Sample, SampleMeta
from benchbench.metrics.bins import x_errors
from benchbench_plugins.detectors.template_line import TemplateLineDetector

RAIL_WIDTH = 90
"""Rail head width in px (about 70 mm at 0.78 mm/px)."""


def draw_roi(rail_x: float, wheel_dx: float, dy: float, rng: np.random.Generator, size: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """A 256×256 RGB RoI: textured background, bright rail head band, dark wheel with a flange; and its points.

    rail_x: x of the gauge-side rail edge; wheel_dx: flange tip relative to it (lateral displacement);
    dy: vertical shift of the scene (bounce). Drawn at 4× and reduced, so edges are anti-aliased.
    """
    s = 4
    big = size * s
    background = cv2.GaussianBlur(rng.normal(95, 25, (big // 8, big // 8)).astype(np.float32), (0, 0), 1.0)
    image = cv2.resize(background, (big, big), interpolation=cv2.INTER_CUBIC)
    slope = 0.08  # the rail edges lean a little, as in perspective
    rail_top_y = 120 + dy
    y_points = rail_top_y + 18
    corners = lambda x0, x1: np.array([[x0 - slope * (0 - y_points), 0], [x1 - slope * (0 - y_points), 0],
                                       [x1 - slope * (size - y_points), size], [x0 - slope * (size - y_points), size]])
    rail = corners(rail_x, rail_x + RAIL_WIDTH)
    cv2.fillPoly(image, [np.round(rail * s).astype(np.int32)], 205.0)
    flange_x, flange_y = rail_x + wheel_dx, rail_top_y + 6
    wheel_centre = (flange_x + 70, flange_y - 190)
    cv2.circle(image, (round(wheel_centre[0] * s), round(wheel_centre[1] * s)), 180 * s, 45.0, -1)
    flange = np.array([[flange_x - 22, flange_y - 60], [flange_x + 60, flange_y - 60], [flange_x + 30, flange_y - 8],
                       [flange_x + 4, flange_y], [flange_x - 2, flange_y - 4]])
    cv2.fillPoly(image, [np.round(flange * s).astype(np.int32)], 30.0)
    image = cv2.resize(image, (size, size), interpolation=cv2.INTER_AREA)
    image = np.clip(image + rng.normal(0, 4, image.shape), 0, 255).astype(np.uint8)
    # Points of the drawing: the flange tip, and the two rail edges at the height of P_r.
    points = np.array([[flange_x + 4 - 0.5, flange_y - 0.5],
                       [rail_x - 0.5, y_points], [rail_x + RAIL_WIDTH - 0.5, y_points]], dtype=np.float32)
    return np.repeat(image[..., None], 3, axis=2), points


def stills(n: int, seed: int) -> list[Sample]:
    """Labelled drawn stills at random places in the RoI."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        image, points = draw_roi(rng.uniform(60, 110), rng.uniform(2, 14), rng.uniform(-15, 15), rng)
        out.append(Sample(image, points, SampleMeta(source=f"still{i}", mm_per_px=0.78)))
    return out


def sequence(n: int, seed: int) -> list[Sample]:
    """A drawn sequence: the wheel moves laterally on the rail (hunting) and bounces."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        wheel_dx = 8 + 6 * np.sin(i / 5)
        image, points = draw_roi(80 + 3 * np.sin(i / 9), wheel_dx, 4 * np.sin(i / 3), rng)
        out.append(Sample(image, points, SampleMeta(source=f"seq/{i}", mm_per_px=0.78, sequence="seq", frame=i)))
    return out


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
    # A still afterwards is not searched near the sequence's points.
    fitted.begin_sequence(stills(1, seed=5))
    assert fitted.sequence is None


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
