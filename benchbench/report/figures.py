"""The error-bin figures of Fig. 9 and 13: stacked bars of the x-error bins per table row, grouped by data."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from benchbench.metrics.bins import BIN_NAMES
from benchbench.report.blocks import constant_keys, index_frame, is_data_key, varying_keys
from benchbench.report.tables import make_table
from benchbench.report.text import MISSING
from benchbench.visual.figures import save_figure

BIN_LABELS: tuple[str, ...] = ("0–1 px", "1–5 px", "5–20 px", "miss (> 20 px)")
BIN_COLOURS: tuple[str, ...] = ("#2b8a3e", "#74b816", "#f59f00", "#e03131")
FIGURE_POINTS: tuple[str, ...] = ("mean3", "P_w", "P_r1")
"""The points (and their mean) that get an error-bin figure each."""


def bin_columns(point: str) -> list[str]:
    """The metric keys of one point's (or mean3's) x-error bins, in bin order."""
    return [f"{b}.{point}" for b in BIN_NAMES]


def _rows(table: pd.DataFrame) -> tuple[list[str], list[str | None], list[str]]:
    """Per line of the figure from the top, its label and its group heading (None for a bar), and the keys
    that name the bars: the data keys that vary head groups of bars, the other keys that vary name the bars."""
    keys = index_frame(table)
    varying = varying_keys(table)
    data = [n for n in varying if is_data_key(n)]
    shown = [n for n in varying if n not in data] or [n for n in keys.columns if not is_data_key(n)][:1] \
        or list(keys.columns[:1])
    labels: list[str] = []
    headings: list[str | None] = []
    previous = None
    for _, row in keys.iterrows():
        group = ", ".join(f"{n}={row[n]}" for n in data if row[n] != MISSING)
        if data and group != previous:
            labels.append("")
            headings.append(group)
            previous = group
        labels.append(", ".join(row[n] for n in shown))
        headings.append(None)
    return labels, headings, shown


def bins_figure(table: pd.DataFrame, point: str, path: Path) -> list[Path]:
    """Stacked bars of the x-error bins of one point per row of `table` (which holds bin_columns(point)), like
    Fig. 9 and 13: rows of one data under its heading, each named by what tells it from its neighbours, what
    every row shares in the title; [] if the table has no bins."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = bin_columns(point)
    if table[columns].isna().all().all():
        return []
    labels, headings, shown = _rows(table)
    bars = [k for k, heading in enumerate(headings) if heading is None]
    title = ", ".join(f"{k}={v}" for k, v in constant_keys(table).items() if k not in shown and v != MISSING)
    # Horizontal bars: the figure grows in height with the rows and every label reads level.
    fig, ax = plt.subplots(figsize=(8, 1.6 + 0.3 * len(labels)))
    left = pd.Series(0.0, index=bars)
    for column, name, colour in zip(columns, BIN_LABELS, BIN_COLOURS):
        values = pd.Series(table[column].fillna(0.0).to_numpy() * 100, index=bars)
        ax.barh(bars, values, left=left, label=name, color=colour)
        left = left + values
    for k, heading in enumerate(headings):
        if heading is not None:
            ax.text(1, k, heading, va="center", ha="left", fontsize=8, fontweight="bold")
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.set_ylim(len(labels) - 0.5, -0.5)  # the first row on top, as in the table
    ax.set_xlabel(f"share of {point} x-errors (%)")
    ax.set_ylabel(", ".join(shown))
    ax.set_title(title, fontsize=8, loc="left")
    ax.set_xlim(0, 100)
    # Outside the axes: bars reach 100%, so any corner inside would hide one of them.
    ax.legend(title="|x error|", loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    fig.tight_layout()
    written = save_figure(fig, path)
    plt.close(fig)
    return written


def write_bins_figures(frame: pd.DataFrame, by: list[str] | None, stem: Path, progress: bool = False) -> list[Path]:
    """The error-bin figure of each of FIGURE_POINTS over the rows of `make_table(frame, by)`, at <stem>_<point>.*;
    with `progress`, a bar on stderr counts them."""
    written: list[Path] = []
    for point in tqdm(FIGURE_POINTS, desc="drawing figures", unit="figure", disable=not progress, file=sys.stderr):
        written.extend(bins_figure(make_table(frame, by, bin_columns(point)), point, stem.with_name(f"{stem.name}_{point}")))
    return written
