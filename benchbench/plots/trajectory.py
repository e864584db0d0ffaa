"""D(t) over the frames of a sequence with and without tracking, and the ground truth (the paper's Fig. 11).

With `delta`, each panel shows ΔD, the system's output: the true D less its mean over the sequence,
and each measured D less the same mean and its own bias (its mean error), so that a line's distance
from the truth is its ΔD error, whose RMSE each legend entry gives.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen before pyplot loads)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from benchbench.metrics.delta import centred_rmse  # noqa: E402
from benchbench.metrics.sequence import displacements, text_column  # noqa: E402
from benchbench.visual.figures import save_figure  # noqa: E402

RAW_COLOUR = "tab:red"
GT_COLOUR = "black"
TRACK_COLOURS = ("tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:olive")
CORNER_COLOUR = "tab:orange"
VERDICT_MARKS: dict[str, tuple[str, str]] = {"inherited": ("v", "▼ inherited"), "corrected": ("o", "○ corrected")}
"""Marker and legend text of the tracker verdicts drawn on its line (accepted frames carry none)."""


@dataclass
class TrackedRun:
    """One run's per-frame table and the name to label its tracked line with."""

    frames: pd.DataFrame
    label: str


def corner_intervals(frame_numbers: np.ndarray, labels: np.ndarray) -> list[tuple[float, float, str]]:
    """(first frame, last frame, label) of each run of consecutive frames with one non-empty corner-case label."""
    intervals: list[tuple[float, float, str]] = []
    for k, (frame, label) in enumerate(zip(frame_numbers, labels)):
        if not label:
            continue
        if intervals and intervals[-1][2] == label and labels[k - 1] == label:
            intervals[-1] = (intervals[-1][0], float(frame), label)
        else:
            intervals.append((float(frame), float(frame), label))
    return intervals


def sequence_names(frames: pd.DataFrame) -> list[str]:
    """The sequences of a table in their order of appearance ("" for stills)."""
    return list(pd.unique(text_column(frames, "sequence")))


def plot_trajectory(
    runs: list[TrackedRun],
    path: str | Path,
    sequences: list[str] | None = None,
    frame_range: tuple[int, int] | None = None,
    delta: bool = False,
) -> list[Path]:
    """The figure (PDF, SVG, PNG at path's stem), one panel per sequence: D (or ΔD) raw, per run's tracker, truth."""
    if not runs:
        raise ValueError("no runs to plot")
    base = runs[0].frames
    names = sequences or [name for name in sequence_names(base) if name]
    if not names:
        raise ValueError("the table holds no sequence (only stills): nothing to draw over time")
    missing = sorted(set(names) - set(sequence_names(base)))
    if missing:
        raise ValueError(f"sequences {missing} not in the table; it has {sequence_names(base)}")
    figure, axes = plt.subplots(len(names), 1, figsize=(12, 3.2 * len(names)), squeeze=False, constrained_layout=True)
    for ax, name in zip(axes[:, 0], names):
        draw_sequence(ax, runs, name, frame_range, delta)
        if delta:  # the ΔD errors differ per sequence: each panel its own legend
            ax.legend(fontsize=7, loc="upper left", ncol=2, framealpha=0.8)
    if not delta:
        handles, labels = axes[0, 0].get_legend_handles_labels()
        figure.legend(handles, labels, loc="outside upper center", fontsize=8, ncol=len(labels), frameon=False)
    written = save_figure(figure, path)
    plt.close(figure)
    return written


def sequence_rows(frames: pd.DataFrame, name: str) -> pd.DataFrame:
    """One sequence's rows in frame order."""
    return frames[text_column(frames, "sequence") == name].sort_values("frame", kind="stable")


def in_range(rows: pd.DataFrame, frame_range: tuple[int, int] | None) -> np.ndarray:
    """(N,) bool: the rows whose frame lies in the range (inclusive), every row without one."""
    if frame_range is None:
        return np.ones(len(rows), dtype=bool)
    return ((rows["frame"] >= frame_range[0]) & (rows["frame"] <= frame_range[1])).to_numpy()


def delta_view(d: pd.Series, truth: pd.Series) -> tuple[np.ndarray, float]:
    """(N,) D as ΔD on the truth's scale (D less its mean error and the truth's mean), and its ΔD RMSE in mm."""
    d, truth = d.to_numpy(dtype=np.float64), truth.to_numpy(dtype=np.float64)
    error = d - truth
    finite = np.isfinite(error)
    if not finite.any():
        return d - np.nanmean(d), float("nan")
    return d - error[finite].mean() - truth[finite].mean(), centred_rmse(error, np.zeros(len(error)))


def draw_sequence(ax: plt.Axes, runs: list[TrackedRun], name: str, frame_range: tuple[int, int] | None,
                  delta: bool = False) -> None:
    """One panel: corner cases shaded, raw D in red, each tracker's D with its verdicts, ground truth dashed."""
    whole = sequence_rows(runs[0].frames, name)
    d_whole = displacements(whole)
    shown = in_range(whole, frame_range)
    rows, d = whole[shown], d_whole[shown]
    frame = rows["frame"].to_numpy()
    for start, end, label in corner_intervals(frame, text_column(rows, "corner_case")):
        ax.axvspan(start - 0.5, end + 0.5, color=CORNER_COLOUR, alpha=0.15, lw=0)
        ax.text((start + end) / 2, 1.0, label, transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=7, color=CORNER_COLOUR)
    truth = d_whole["D_gt_mm"]
    has_truth = bool(truth.notna().any())
    centre = float(truth.mean()) if delta and has_truth else 0.0

    def line(values: pd.Series, truth_of_rows: pd.Series) -> tuple[np.ndarray, str]:
        """A line's values as drawn (D, or ΔD with delta) and its legend suffix (the ΔD RMSE with delta)."""
        if not (delta and has_truth):
            return values.to_numpy(dtype=np.float64), ""
        view, rmse = delta_view(values, truth_of_rows)
        return view, f" (ΔD RMSE {rmse:.2f} mm)"

    raw, raw_suffix = line(d_whole["D_raw_mm"], truth)
    ax.plot(frame, raw[shown], color=RAW_COLOUR, lw=0.8, label=f"without tracker (raw detection){raw_suffix}")
    for run, colour in zip(runs, TRACK_COLOURS):
        tracked = sequence_rows(run.frames, name)
        d_tracked = displacements(tracked)
        values, suffix = line(d_tracked["D_pred_mm"], d_tracked["D_gt_mm"])
        keep = in_range(tracked, frame_range)
        frames_of_run = tracked["frame"].to_numpy()[keep]
        ax.plot(frames_of_run, values[keep], color=colour, lw=1.1, label=f"with {run.label}{suffix}")
        verdicts = text_column(tracked, "verdict")[keep]
        for verdict, (marker, _) in VERDICT_MARKS.items():
            marked = verdicts == verdict
            ax.plot(frames_of_run[marked], values[keep][marked], marker, color=colour, ms=3, alpha=0.6, lw=0)
    if has_truth:
        ax.plot(frame, truth.to_numpy()[shown] - centre, color=GT_COLOUR, lw=1.0, ls="--", label="ground truth")
    quantity = "ΔD, the change of the lateral displacement" if delta else "lateral displacement of the wheel on the rail"
    marks = ", ".join(text for _, text in VERDICT_MARKS.values())
    ax.set_title(f"{name}: {quantity} ({marks} frames)", fontsize=10, loc="left")
    ax.set_xlabel("frame (number in the sequence)")
    ax.set_ylabel("ΔD (mm)" if delta else "D (mm)")
    ax.grid(alpha=0.3)
    finite = np.concatenate([np.asarray(drawn.get_ydata(), dtype=np.float64) for drawn in ax.get_lines()[1:]])
    finite = finite[np.isfinite(finite)]
    if finite.size:
        # the raw line's outliers would flatten the rest: keep the view on the tracked and true D
        low, high = np.percentile(finite, [0.5, 99.5])
        margin = max(2.0, 0.5 * (high - low))
        ax.set_ylim(low - margin, high + margin)
