"""The `frame_anchor` tracker on drawn RoIs: keys held through occlusions, anchors fixed by the detections."""

from __future__ import annotations

import numpy as np
import pytest

from benchbench.core.config import build_plugin
from benchbench.metrics.sequence import sequence_metrics
from benchbench_plugins.trackers.bands import UNREGISTERED
from benchbench_plugins.trackers.registration import Band, FrameKey, prepared
from support.drawn_rois import draw_roi
from support.drawn_sequences import DRAWN_BANDS, MM, drawn_sequence, frames_table

VIEW_SHIFTS = (0.4, -0.7, 1.1, 0.2, -0.3, 0.8, -1.0, 0.0)
"""The rail's shifts (px) in the views a key is remade from."""

OCCLUDED = slice(40, 70)
"""Frames on which something covers both bands and the detector is pulled 6 px off, as weeds do."""


def occluded_sequence(seed: int) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """120 drawn frames, both bands covered by fresh noise on OCCLUDED; the true points and noisy, there biased, detections."""
    images, truth = drawn_sequence(120, seed=seed)
    rng = np.random.default_rng(seed + 100)
    for i in range(OCCLUDED.start, OCCLUDED.stop):
        images[i] = rng.integers(0, 255, images[i].shape, dtype=np.uint8)
    detection = truth + rng.normal(0.0, 1.5, truth.shape)
    detection[OCCLUDED, :, 0] += np.array([6.0, 2.0, 2.0])
    return images, truth, detection


def with_fastening(image: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The drawn RoI with a dark block beside the rail's field-side edge, across the rail band's rows."""
    y, x = int(points[1, 1]), int(points[2, 0])
    image[y - 6 : y + 6, x + 2 : x + 12] = 20
    return image


def rail_keys(seed: int, fastened_views: int) -> tuple[FrameKey, FrameKey, np.random.Generator]:
    """A rail key of one drawn frame and one remade from VIEW_SHIFTS' views, the key frame and the first
    `fastened_views` views with a fastening beside the rail (none where 0: then the key frame is clean too)."""
    rng = np.random.default_rng(seed)
    first, points = draw_roi(80.0, 8.0, 0.0, rng)
    if fastened_views:
        first = with_fastening(first, points)
    band = Band.clipped(points[1, 0] - 12, points[2, 0] + 12, points[1, 1] - 3, points[1, 1] + 3, first.shape)
    single = FrameKey.of(prepared(first, 1.0), band, 4)
    remade = FrameKey.of(prepared(first, 1.0), band, 4, frames=len(VIEW_SHIFTS), unsteady_share=0.3)
    for k, shift in enumerate(VIEW_SHIFTS):
        assert remade.learning
        image, moved = draw_roi(80.0 + shift, 8.0, 0.0, rng)
        remade.add_view(prepared(with_fastening(image, moved) if k < fastened_views else image, 1.0), shift)
    assert not remade.learning and remade.mask is not None
    return single, remade, rng


def shift_errors(keys: dict[str, FrameKey], rng: np.random.Generator) -> dict[str, float]:
    """RMS error (px) of each key's match on drawn frames with the rail shifted by −3 … 3 px over new backgrounds."""
    errors: dict[str, list[float]] = {name: [] for name in keys}
    for shift in np.linspace(-3.0, 3.0, 13):
        image = prepared(draw_roi(80.0 + shift, 8.0, 0.0, rng)[0], 1.0)
        for name, key in keys.items():
            errors[name].append(key.match(image, 0.0).dx - shift)
    return {name: float(np.sqrt(np.mean(np.square(e)))) for name, e in errors.items()}


def test_a_key_remade_from_views_drops_a_fastening_that_was_in_its_frame():
    single, remade, rng = rail_keys(seed=3, fastened_views=2)
    errors = shift_errors({"single": single, "remade": remade}, rng)
    assert errors["remade"] < 0.1 < errors["single"], errors


def test_a_remade_key_keeps_the_outlines_whose_contrast_changes_with_the_background():
    single, remade, rng = rail_keys(seed=4, fastened_views=0)
    # the rail's edges (columns 8 from each end of the template) are matched; the background beyond them mostly not
    assert remade.mask[:, 7:10].all() and remade.mask[:, -10:-7].all()
    assert remade.mask[:, :5].mean() < 0.2 and remade.mask[:, -5:].mean() < 0.2
    errors = shift_errors({"single": single, "remade": remade}, rng)
    assert errors["remade"] < 0.1 and errors["single"] < 0.1, errors


def d_error_mm(table, rows: slice | np.ndarray) -> np.ndarray:
    """D's error in mm of the tracked points on some rows, less its mean over the whole run."""
    error = ((table["pred_P_w_x"] - table["pred_P_r1_x"]) - (table["gt_P_w_x"] - table["gt_P_r1_x"])).to_numpy() * MM
    return (error - error.mean())[rows]


def test_frame_anchor_follows_the_outlines_far_better_than_noisy_points():
    images, truth = drawn_sequence(90, seed=1)
    detection = truth + np.random.default_rng(2).normal(0.0, 1.5, truth.shape)
    plain = sequence_metrics(frames_table(images, truth, detection, build_plugin("tracker", {"name": "none"})))
    anchored = sequence_metrics(frames_table(images, truth, detection,
                                             build_plugin("tracker", {"name": "frame_anchor", **DRAWN_BANDS})))
    assert anchored["disp_drmse_mm"] < 0.3 * plain["disp_drmse_mm"]
    assert anchored["disp_gain"] == pytest.approx(1.0, abs=0.1)


def test_a_key_is_held_through_an_occlusion_and_its_anchor_resumes_after_it():
    images, truth, detection = occluded_sequence(seed=7)
    whole = frames_table(images, truth, detection, build_plugin("tracker", {"name": "frame_anchor", **DRAWN_BANDS}))
    assert all(UNREGISTERED in whole.loc[i, "fired_rules"] for i in range(OCCLUDED.start, OCCLUDED.stop))
    # coasting, the points hardly follow the biased detections: far less than their 6 px
    assert (np.abs(whole.loc[OCCLUDED.start:OCCLUDED.stop - 1, "pred_P_w_x"] - truth[OCCLUDED, 0, 0]) < 2.5).all()
    # after it, the points are again the held keys' anchors plus the bands' displacements
    after = np.arange(OCCLUDED.stop + 2, len(images))
    assert np.sqrt(np.mean(d_error_mm(whole, after) ** 2)) < 0.3


def test_the_keys_survive_the_occlusion_while_frame_flow_drifts_through_it():
    images, truth, detection = occluded_sequence(seed=8)
    anchor = build_plugin("tracker", {"name": "frame_anchor", **DRAWN_BANDS})
    frames_table(images[:OCCLUDED.start], truth, detection, anchor)
    before = [held.key for held in anchor.keys]
    for k in range(OCCLUDED.start, len(images)):
        anchor.update(detection[k].astype(np.float32), k / 30.0, frame=images[k])
    assert [held.key for held in anchor.keys] == before  # the same key objects: none was made anew
    runs = {name: frames_table(images, truth, detection, build_plugin("tracker", {"name": name, **DRAWN_BANDS}))
            for name in ("frame_anchor", "frame_flow")}
    after = np.arange(OCCLUDED.stop + 2, len(images))
    errors = {name: np.sqrt(np.mean(d_error_mm(table, after) ** 2)) for name, table in runs.items()}
    assert errors["frame_anchor"] < 0.6 * errors["frame_flow"], errors


def test_a_key_that_does_not_match_for_hold_frames_is_made_anew():
    images, truth, detection = occluded_sequence(seed=9)
    tracker = build_plugin("tracker", {"name": "frame_anchor", **DRAWN_BANDS, "hold_frames": 5})
    frames_table(images[:OCCLUDED.start], truth, detection, tracker)
    before = [held.key for held in tracker.keys]
    for k in range(OCCLUDED.start, OCCLUDED.start + 7):
        tracker.update(detection[k].astype(np.float32), k / 30.0, frame=images[k])
    assert all(held.key is not old for held, old in zip(tracker.keys, before))


def test_frame_anchor_wants_frames_and_refuses_bad_options_by_name():
    assert build_plugin("tracker", {"name": "frame_anchor"}).wants_frames
    with pytest.raises(Exception, match="hold_frames=-1: expected an integer >= 0"):
        build_plugin("tracker", {"name": "frame_anchor", "hold_frames": -1})
    with pytest.raises(Exception, match="min_score=2"):
        build_plugin("tracker", {"name": "frame_anchor", "min_score": 2})
    with pytest.raises(Exception, match="key_frames=0"):
        build_plugin("tracker", {"name": "frame_anchor", "key_frames": 0})
    with pytest.raises(Exception, match="key_unsteady_share=1"):
        build_plugin("tracker", {"name": "frame_anchor", "key_unsteady_share": 1.0})
