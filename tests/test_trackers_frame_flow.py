"""The `frame_flow` tracker on drawn RoIs: the wheel's and the rail's outlines shift by known sub-pixel amounts."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from benchbench.core.config import build_plugin
from benchbench.metrics.sequence import sequence_metrics
from benchbench_plugins.trackers.bands import UNREGISTERED
from benchbench_plugins.trackers.registration import Band, StructureKey, band_shift, prepared
from benchbench.data.labelme import write_image
from benchbench.data.sequence_layout import FRAMES_DIR, GT, META
from benchbench.data.video import VideoWriter
from support.drawn_rois import draw_roi
from support.drawn_sequences import DRAWN_BANDS, MM, drawn_sequence, frames_table
from support.inprocess import run_once

def test_band_shift_recovers_sub_pixel_shifts_of_drawn_outlines():
    rng = np.random.default_rng(0)
    reference, points = draw_roi(80.0, 8.0, 0.0, rng)
    rail = Band.clipped(points[1, 0] - 12, points[2, 0] + 12, points[1, 1] - 4, points[1, 1] + 10, reference.shape)
    before = prepared(reference, 1.0)
    for shift in (0.25, 0.5, 1.25, -0.75):
        moved, _ = draw_roi(80.0 + shift, 8.0, 0.0, rng)
        found = band_shift(before, prepared(moved, 1.0), rail, 4)
        assert found.dx == pytest.approx(shift, abs=0.1)
        assert found.score > 0.9


def test_a_median_key_recovers_sub_pixel_shifts_of_the_rail_while_the_background_runs_past():
    rng = np.random.default_rng(4)
    first, points = draw_roi(80.0, 8.0, 0.0, rng)
    rail = Band.clipped(points[1, 0] - 12, points[2, 0] + 12, points[1, 1] - 4, points[1, 1] + 10, first.shape)
    key = StructureKey(frames=3, mask_share=0.6, search=4)
    top = points[1, 1] - 4
    # three frames in place, each over another background, make the key
    assert not key.ready and key.add(prepared(first, 1.0), rail, top)
    for _ in range(2):
        assert key.add(prepared(draw_roi(80.0, 8.0, 0.0, rng)[0], 1.0), rail, top)
    assert key.ready
    for shift in (0.3, 0.8, 1.6, 2.7):
        found = key.match(prepared(draw_roi(80.0 + shift, 8.0, 0.0, rng)[0], 1.0), top)
        assert found.dx == pytest.approx(shift, abs=0.3) and found.score > 0.8
        key.dx = found.dx  # the search follows the rail, as the tracker does


def test_frame_flow_with_a_median_rail_key_follows_the_motion_too():
    images, truth = drawn_sequence(90, seed=1)
    detection = truth + np.random.default_rng(2).normal(0.0, 1.5, truth.shape)
    plain = sequence_metrics(frames_table(images, truth, detection, build_plugin("tracker", {"name": "none"})))
    tracker = build_plugin("tracker", {"name": "frame_flow", **DRAWN_BANDS, "rail_key_frames": 3})
    median = sequence_metrics(frames_table(images, truth, detection, tracker))
    assert median["disp_drmse_mm"] < 0.35 * plain["disp_drmse_mm"]
    assert median["disp_gain"] == pytest.approx(1.0, abs=0.1)
    with pytest.raises(Exception, match="rail_key_frames=0: expected an integer >= 1"):
        build_plugin("tracker", {"name": "frame_flow", "rail_key_frames": 0})


def test_a_wheel_band_that_jumps_between_frames_is_not_taken_for_the_wheels_motion():
    images, truth = drawn_sequence(40, seed=6)
    x, y = np.round(truth[0, 0]).astype(int)
    for i in range(20, 25):
        # what covers the flange's band on these frames moves 3 px at once, as weeds passing over it do
        band = images[i][y - 80 : y - 12, x - 42 : x + 22]
        images[i][y - 80 : y - 12, x - 42 : x + 22] = np.roll(band, 3, axis=1)
    capped = frames_table(images, truth, truth, build_plugin("tracker", {"name": "frame_flow", **DRAWN_BANDS}))
    free = frames_table(images, truth, truth, build_plugin("tracker", {"name": "frame_flow", **DRAWN_BANDS,
                                                                       "wheel_max_step_px": 10.0}))
    assert abs(free.loc[22, "pred_P_w_x"] - truth[22, 0, 0]) > 2.0  # followed the false jump
    assert UNREGISTERED in capped.loc[20, "fired_rules"]
    assert (np.abs(capped["pred_P_w_x"] - truth[:, 0, 0]) < 0.5).all()


def test_frames_are_passed_only_to_trackers_that_want_them():
    assert build_plugin("tracker", {"name": "frame_flow"}).wants_frames
    assert not any(build_plugin("tracker", {"name": name}).wants_frames for name in ("none", "rule_engine", "kalman"))


def test_frame_flow_follows_the_outlines_far_better_than_noisy_points():
    images, truth = drawn_sequence(90, seed=1)
    detection = truth + np.random.default_rng(2).normal(0.0, 1.5, truth.shape)
    trackers = {"none": {}, "kalman": {}, "frame_flow": DRAWN_BANDS}
    runs = {name: sequence_metrics(frames_table(images, truth, detection, build_plugin("tracker", {"name": name, **options})))
            for name, options in trackers.items()}
    assert runs["frame_flow"]["disp_drmse_mm"] < 0.35 * runs["none"]["disp_drmse_mm"]
    assert runs["frame_flow"]["disp_drmse_mm"] < 0.6 * runs["kalman"]["disp_drmse_mm"]
    assert runs["frame_flow"]["disp_gain"] == pytest.approx(1.0, abs=0.1)


def test_a_frame_it_cannot_register_keeps_the_rule_engines_verdict():
    images, truth = drawn_sequence(30, seed=3)
    images[20] = np.zeros_like(images[20])  # the camera blinded: nothing to register
    detection = truth.copy()
    detection[20, 0, 0] += 20.0  # and the detector's wheel point far off: rule 5 rejects it
    tracker = build_plugin("tracker", {"name": "frame_flow", **DRAWN_BANDS})
    table = frames_table(images, truth, detection, tracker)
    assert table.loc[20, "verdict"] == "inherited"
    assert UNREGISTERED in table.loc[20, "fired_rules"] and "rule5" in table.loc[20, "fired_rules"]
    assert abs(table.loc[20, "pred_P_w_x"] - truth[20, 0, 0]) < 1.0  # held, not moved to the outlier
    assert (table.loc[:19, "verdict"] == "accepted").all()
    assert UNREGISTERED not in ";".join(table.loc[:19, "fired_rules"])


@pytest.mark.parametrize("tracker", ["frame_flow", "frame_anchor"])
def test_a_frame_tracker_runs_on_labelled_sequences_and_on_a_video(tmp_path, tracker: str) -> None:
    images, truth = drawn_sequence(12, seed=5)
    folder = tmp_path / "data" / "drawn"
    (folder / FRAMES_DIR).mkdir(parents=True)
    for k, image in enumerate(images):
        write_image(folder / FRAMES_DIR / f"{k:06d}.png", image)
    rows = [f"{k},{k / 30!r}," + ",".join(f"{v:.3f}" for v in truth[k].reshape(6)) for k in range(len(images))]
    (folder / GT).write_text("frame,time_s,x_w,y_w,x_r1,y_r1,x_r2,y_r2\n" + "\n".join(rows) + "\n")
    (folder / META).write_text(json.dumps({"fps": 30.0, "mm_per_px": MM}))
    options = ["refiner=none", f"tracker={tracker}",
               *(f"tracker.{key}=[{','.join(map(str, value))}]" for key, value in DRAWN_BANDS.items())]
    record = run_once(tmp_path / "labelled", "dataset=labelled_sequences", f"dataset.root={tmp_path / 'data'}",
                      "detector=template_line", *options)
    assert record.status == "ok", record.error
    assert record.metrics["n_frames@drawn"] == 12 and np.isfinite(record.metrics["disp_drmse_mm"])
    frames = pd.read_csv(tmp_path / "labelled" / record.artifacts["predictions"])
    registered = ~frames["fired_rules"].astype("string").fillna("").str.contains(UNREGISTERED)
    assert registered[1:].mean() > 0.5  # the frames reached the tracker, and most of them registered
    writer = VideoWriter(tmp_path / "clip.avi", 30.0, (256, 256))
    for image in images:
        writer.write(image)
    writer.close()
    # an unlabelled video: a detector that needs no fitting on labels
    video = run_once(tmp_path / "video", "dataset=video", f"dataset.path={tmp_path / 'clip.avi'}", "roi=fixed",
                     "detector=lightpointnet", *options)
    assert video.status == "ok", video.error
    assert video.metrics["n_frames"] == 12
