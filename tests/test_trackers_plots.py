"""Pictures of tracked sequences: the D(t) trajectory PNG (Fig. 11) and the tracked-points video (Fig. 12)."""

from __future__ import annotations

import html
import subprocess
import sys

import cv2
import numpy as np
import pandas as pd
import pytest

from benchbench.core.config import build_plugin
from benchbench.plots.__main__ import main, tracker_label
from benchbench.metrics.delta import centred_rmse
from benchbench.metrics.sequence import displacements, read_frames
from benchbench.plots.trajectory import TrackedRun, corner_intervals, delta_view, plot_trajectory
from benchbench.visual.tracked import VERDICT_COLOURS, draw_tracked_frame, write_tracked_video
from support.figures import assert_figure_files
from support.planted_trajectories import plant, frames_table


def tables(tmp_path):
    """Two run folders (rule_engine, kalman) over two planted sequences, each with predictions.csv."""
    paths = []
    for name in ("rule_engine", "kalman"):
        tracker = build_plugin("tracker", {"name": name})
        frames = pd.concat(
            [frames_table(plant(n=300, seed=1), tracker, "seq_a"), frames_table(plant(n=200, seed=2), tracker, "seq_b")],
            ignore_index=True,
        )
        run_dir = tmp_path / name
        (run_dir / ".hydra").mkdir(parents=True)
        (run_dir / ".hydra" / "config.yaml").write_text(f"tracker:\n  name: {name}\n")
        frames.to_csv(run_dir / "predictions.csv", index=False)
        paths.append(run_dir)
    return paths


def test_corner_intervals():
    labels = np.array(["", "veg", "veg", "", "veg", "switch", "switch"])
    assert corner_intervals(np.arange(7), labels) == [(1.0, 2.0, "veg"), (4.0, 4.0, "veg"), (5.0, 6.0, "switch")]


def test_trajectory_command_draws_every_sequence(tmp_path):
    runs = tables(tmp_path)
    out = tmp_path / "fig11.png"
    assert main(["trajectory", str(runs[0]), str(runs[1] / "predictions.csv"), "--out", str(out)]) == 0
    assert_figure_files(tmp_path / "fig11", ["D (mm)", "frame (number in the sequence)", "seq_b"])
    image = cv2.imread(str(out))
    assert image is not None and image.shape[0] > 1500  # two panels of 3.2 in stacked, at 300 dpi
    # the raw line is red, tracked lines blue and green: all three colours are on the picture
    rgb = image[..., ::-1].astype(int)
    for colour in ((214, 39, 40), (31, 119, 180), (44, 160, 44)):
        assert (np.abs(rgb - colour).sum(axis=2) < 30).sum() > 200, colour


def test_trajectory_of_one_sequence_and_range(tmp_path):
    runs = tables(tmp_path)
    main(["trajectory", str(runs[0]), "--sequence", "seq_b", "--frames", "50:150"])
    image = cv2.imread(str(runs[0] / "trajectory.png"))
    assert image is not None and image.shape[0] < 1200  # one panel


def test_legend_labels(tmp_path):
    runs = tables(tmp_path)
    assert tracker_label(runs[1] / "predictions.csv") == "tracker kalman"  # from the run's Hydra config
    assert tracker_label(tmp_path / "e2e_kalman.csv") == "e2e_kalman"
    assert main(["trajectory", str(runs[0]), "--label", "a", "--label", "b"]) == 2  # more labels than runs


def test_trajectory_refuses_unknown_sequences_and_stills(tmp_path):
    frames = frames_table(plant(n=100, seed=0, bursts=1), build_plugin("tracker", {"name": "none"}))
    with pytest.raises(ValueError, match="not in the table"):
        plot_trajectory([TrackedRun(frames, "none")], tmp_path / "x.png", sequences=["nope"])
    frames["sequence"] = ""
    with pytest.raises(ValueError, match="only stills"):
        plot_trajectory([TrackedRun(frames, "none")], tmp_path / "x.png")


def test_help_runs_as_a_module():
    result = subprocess.run([sys.executable, "-m", "benchbench.plots", "trajectory", "--help"], capture_output=True, text=True)
    assert result.returncode == 0 and "corner-case" in result.stdout


def test_drawn_points_have_the_verdict_colour():
    image = np.full((64, 64, 3), 90, dtype=np.uint8)
    points = np.array([[40.0, 30.0], [20.0, 32.0], [55.0, 32.0]])
    for verdict, colour in VERDICT_COLOURS.items():
        drawn = draw_tracked_frame(image, points, verdict, mm_per_px=0.78, scale=2)
        assert drawn.shape == (128, 128, 3)
        # P_w at pixel (x=40, y=30) is at (81, 61) after doubling
        np.testing.assert_array_equal(drawn[61, 81], colour)


def test_video_is_written_and_reads_back(tmp_path):
    n = 12
    rng = np.random.default_rng(0)
    images = [rng.integers(0, 255, (64, 80, 3), dtype=np.uint8) for _ in range(n)]
    points = np.repeat(np.array([[[40.0, 30.0], [20.0, 32.0], [60.0, 32.0]]]), n, axis=0)
    verdicts = ["accepted"] * 10 + ["inherited", "corrected"]
    path = write_tracked_video(iter(images), points, verdicts, tmp_path / "tracked.mp4", fps=30.0, mm_per_px=0.78)
    capture = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    assert len(frames) == n and frames[0].shape == (128, 160, 3)
    # the inherited frame's P_w is red-ish after lossy compression (BGR from OpenCV)
    b, g, r = frames[10][61, 81].astype(int)
    assert r > 150 and g < 120 and b < 120


def test_video_checks_its_inputs(tmp_path):
    images = [np.zeros((32, 32, 3), np.uint8)] * 3
    points = np.zeros((3, 3, 2))
    with pytest.raises(ValueError, match="must end in"):
        write_tracked_video(images, points, ["accepted"] * 3, tmp_path / "x.gif", fps=30)
    with pytest.raises(ValueError, match="one verdict per frame"):
        write_tracked_video(images, points, ["accepted"] * 2, tmp_path / "x.mp4", fps=30)
    with pytest.raises(ValueError, match="2 images for 3"):
        write_tracked_video(images[:2], points, ["accepted"] * 3, tmp_path / "x.mp4", fps=30)


def test_delta_view_removes_the_bias_and_gives_the_delta_error():
    truth = pd.Series(10.0 + np.sin(np.linspace(0, 6, 200)))
    noise = np.random.default_rng(0).normal(0.0, 0.3, 200)
    view, rmse = delta_view(truth + 2.5 + noise, truth)  # a constant bias of 2.5 mm on top of the noise
    assert np.mean(view - (truth - truth.mean())) == pytest.approx(0.0, abs=1e-12)
    assert rmse == pytest.approx(np.std(noise), rel=1e-9)


def test_delta_trajectory_names_each_lines_delta_error(tmp_path):
    runs = tables(tmp_path)
    out = tmp_path / "delta.png"
    assert main(["trajectory", str(runs[0]), str(runs[1]), "--delta", "--out", str(out)]) == 0
    svg = html.unescape((tmp_path / "delta.svg").read_text())
    assert "ΔD (mm)" in svg and "▼ inherited" in svg and "○ corrected" in svg
    frames = read_frames(runs[1] / "predictions.csv")
    d = displacements(frames[frames["sequence"] == "seq_a"])
    kalman = centred_rmse((d["D_pred_mm"] - d["D_gt_mm"]).to_numpy(), np.zeros(len(d)))
    assert f"with tracker kalman (ΔD RMSE {kalman:.2f} mm)" in svg
