"""The `frame_anchor` tracker on drawn RoIs: keys held through occlusions, anchors fixed by the detections."""

from __future__ import annotations

import numpy as np
import pytest

from benchbench.core.config import build_plugin
from benchbench.metrics.sequence import sequence_metrics
from benchbench_plugins.trackers.bands import UNREGISTERED
from support.drawn_sequences import DRAWN_BANDS, MM, drawn_sequence, frames_table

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
