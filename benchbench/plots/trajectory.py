"""D(t) over the frames of a sequence with and without tracking, and the ground truth (the paper's Fig. 11)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen before pyplot loads)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from benchbench.metrics.sequence import displacements, text_column  # noqa: E402
from benchbench.visual.figures import save_figure  # noqa: E402

RAW_COLOUR = "tab:red"
GT_COLOUR = "black"
TRACK_COLOURS = ("tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:olive")
CORNER_COLOUR = "tab:orange"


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
) -> list[Path]:
    """The figure (PDF, SVG, PNG at path's stem), one panel per sequence: D raw, per run's tracker, and truth."""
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
        draw_sequence(ax, runs, name, frame_range)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside upper center", fontsize=8, ncol=len(labels), frameon=False)
    written = save_figure(figure, path)
    plt.close(figure)
    return written


def sequence_rows(frames: pd.DataFrame, name: str, frame_range: tuple[int, int] | None) -> pd.DataFrame:
    """One sequence's rows in frame order, cut to the frame range if given."""
    rows = frames[text_column(frames, "sequence") == name].sort_values("frame", kind="stable")
    if frame_range is not None:
        rows = rows[(rows["frame"] >= frame_range[0]) & (rows["frame"] <= frame_range[1])]
    return rows


def draw_sequence(ax: plt.Axes, runs: list[TrackedRun], name: str, frame_range: tuple[int, int] | None) -> None:
    """One panel: corner cases shaded, raw D in red, each tracker's D, ground truth dashed."""
    rows = sequence_rows(runs[0].frames, name, frame_range)
    frame = rows["frame"].to_numpy()
    d = displacements(rows)
    for start, end, label in corner_intervals(frame, text_column(rows, "corner_case")):
        ax.axvspan(start - 0.5, end + 0.5, color=CORNER_COLOUR, alpha=0.15, lw=0)
        ax.text((start + end) / 2, 1.0, label, transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=7, color=CORNER_COLOUR)
    ax.plot(frame, d["D_raw_mm"], color=RAW_COLOUR, lw=0.8, label="without tracker (raw detection)")
    for run, colour in zip(runs, TRACK_COLOURS):
        tracked = sequence_rows(run.frames, name, frame_range)
        d_tracked = displacements(tracked)["D_pred_mm"].to_numpy()
        ax.plot(tracked["frame"], d_tracked, color=colour, lw=1.1, label=f"with {run.label}")
        rejected = text_column(tracked, "verdict") == "inherited"
        ax.plot(tracked["frame"].to_numpy()[rejected], d_tracked[rejected], "v", color=colour, ms=3, alpha=0.6, lw=0)
    if d["D_gt_mm"].notna().any():
        ax.plot(frame, d["D_gt_mm"], color=GT_COLOUR, lw=1.0, ls="--", label="ground truth")
    ax.set_title(f"{name}: lateral displacement of the wheel on the rail (▼ inherited frames)", fontsize=10, loc="left")
    ax.set_xlabel("frame (number in the sequence)")
    ax.set_ylabel("D (mm)")
    ax.grid(alpha=0.3)
    finite = np.concatenate([d[c].to_numpy() for c in ("D_gt_mm", "D_pred_mm")])
    finite = finite[np.isfinite(finite)]
    if finite.size:
        # the raw line's outliers would flatten the rest: keep the view on the tracked and true D
        low, high = np.percentile(finite, [0.5, 99.5])
        margin = max(2.0, 0.5 * (high - low))
        ax.set_ylim(low - margin, high + margin)
