"""Honest rows: which records may share a row (same resolved config but the seed), and their mean ± std."""

from __future__ import annotations

from typing import Iterable

import pandas as pd

from benchbench.report.blocks import is_data_key

AXES: tuple[str, ...] = ("detector", "refiner", "tracker", "corruption", "backend", "dataset", "roi")
NO_EFFECT: tuple[str, ...] = ("cfg.force", "cfg.output.", "cfg.dataset.cache_dir", "cfg.dataset.workers")
"""Options that change where and whether a run writes, never what it measures."""
STD = " (std)"
"""Suffix of the column holding a metric's standard deviation over the seeds of a row."""
SAMPLE_METRICS: tuple[str, ...] = ("n_samples", "n_frames")
RECORDS = "records"
"""Column a table gets on request: per row, the files of the records it averages."""


def is_seed(column: str) -> bool:
    """True for a seed option (cfg.seed, cfg.dataset.seed, ...): seeds of one row are averaged."""
    return column.startswith("cfg.") and column.rsplit(".", 1)[-1] == "seed"


def config_columns(frame: pd.DataFrame) -> list[str]:
    """The config options of the records that may tell rows apart: all but seeds and options without effect."""
    return [c for c in frame.columns if c.startswith("cfg.") and not is_seed(c) and not c.startswith(NO_EFFECT)]


def hashable(frame: pd.DataFrame, columns: Iterable[str]) -> pd.DataFrame:
    """The columns with lists as their text, so that pandas can group by them; missing stays missing."""
    return frame.assign(**{c: frame[c].map(lambda v: repr(v) if isinstance(v, (list, dict)) else v)
                           for c in columns})


def varying(frame: pd.DataFrame, by: list[str], columns: Iterable[str]) -> list[str]:
    """The columns whose value differs between records of one row of `by` (missing counts as a value)."""
    keys = [frame[c].astype(object).map(repr) for c in by] if by else [pd.Series(0, index=frame.index)]
    return [c for c in columns
            if frame[c].astype(object).map(repr).groupby(keys, dropna=False).nunique().max() > 1]


def honest_by(frame: pd.DataFrame, by: list[str], candidates: Iterable[str] | None = None) -> list[str]:
    """`by` plus, one at a time, every axis, then option of the data, then other config option (or only `candidates`)
    that differs within a row."""
    by = list(by)
    if candidates is None:
        options = config_columns(frame)
        # the data's own options first: two runs on other data are other rows whatever else differs
        phases = [[c for c in AXES if c in frame.columns], [c for c in options if is_data_key(c)],
                  [c for c in options if not is_data_key(c)]]
    else:
        phases = [list(candidates)]
    for pool in phases:
        pool = [c for c in pool if c not in by]
        while left := varying(frame, by, pool):
            # the option of most values first: it usually explains the others (dataset.name before dataset.fps)
            by.append(max(left, key=lambda c: (frame[c].astype(object).map(repr).nunique(), -left.index(c))))
            pool.remove(by[-1])
    return by


def aggregate(frame: pd.DataFrame, by: list[str], metrics: list[str]) -> pd.DataFrame:
    """One row per `by` group: n records, samples where they differ from n, each metric's mean and its std."""
    data = hashable(frame, by)
    data[metrics] = data[metrics].apply(pd.to_numeric, errors="coerce")
    grouped = data.groupby(by, dropna=False, sort=True)
    table = grouped[metrics].mean()
    table.insert(0, "n", grouped.size())
    samples = next((c for c in SAMPLE_METRICS if c in data.columns), None)
    if samples is not None and samples not in metrics:  # a table that shows its frames needs no samples too
        counts = grouped[samples].apply(lambda s: pd.to_numeric(s, errors="coerce").sum(min_count=1))
        if (counts.notna() & (counts != table["n"])).any():
            table.insert(1, "samples", counts)
    spread = grouped[metrics].std()
    for metric in metrics:
        if (spread[metric] > 0).any():  # identical values (a network's size) need no ± 0
            table.insert(table.columns.get_loc(metric) + 1, metric + STD, spread[metric])
    return table


def row_values(frame: pd.DataFrame, by: list[str], column: str) -> pd.Series:
    """Per row of `by` (in the order of `aggregate`), the list of `column`'s values of its records."""
    return hashable(frame, by).groupby(by, dropna=False, sort=True)[column].agg(list)


def row_statuses(frame: pd.DataFrame, by: list[str]) -> pd.Series:
    """Per row of `by`, the statuses of its records joined: 'ok', 'unavailable', 'failed/ok', ..."""
    return row_values(frame, by, "status").map(lambda s: "/".join(sorted(set(s))))
