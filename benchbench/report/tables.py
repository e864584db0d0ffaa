"""The report's tables from the records table: rows of one config but the seed (mean ± std), and the paper's Tab. 4."""

from __future__ import annotations

import pandas as pd

from benchbench.metrics.sequence import implausibility_table
from benchbench.records.headline import HEADLINE_METRICS
from benchbench.records.table import RECORD
from benchbench.report.blocks import data_first
from benchbench.report.grouping import RECORDS, aggregate, honest_by, row_statuses, row_values
from benchbench.report.reference import SOURCE

DEFAULT_BY: tuple[str, ...] = ("detector", "tracker", "corruption")
DEFAULT_METRICS: tuple[str, ...] = HEADLINE_METRICS


def resolve_column(frame: pd.DataFrame, name: str) -> str:
    """The column a --by/--metrics name means: itself, or the config option cfg.<name>."""
    for candidate in (name, f"cfg.{name}"):
        if candidate in frame.columns:
            return candidate
    return name


def row_keys(data: pd.DataFrame, by: list[str] | None) -> list[str]:
    """The columns rows are keyed by: `by`, or by default DEFAULT_BY plus every axis and option that varies,
    those naming the data first.

    Raises ValueError naming the options in which records of one row of an explicit `by` differ.
    """
    if by is None:
        return data_first(honest_by(data, [c for c in DEFAULT_BY if c in data.columns]))
    columns = [resolve_column(data, b) for b in by]
    unknown = [b for b, c in zip(by, columns) if c not in data.columns]
    if unknown:
        raise ValueError(f"--by {', '.join(unknown)}: no such column; records have axes and cfg.* options")
    extra = honest_by(data, columns)[len(columns):]
    if extra:
        raise ValueError(f"--by {','.join(by)} would average records that differ in "
                         f"{', '.join(c.removeprefix('cfg.') for c in extra)}: add them to --by or leave --by out")
    return columns


def make_table(frame: pd.DataFrame, by: list[str] | None, metrics: list[str],
               include_all: bool = False, records: bool = False) -> pd.DataFrame:
    """Rows keyed by `by` (None: every axis and option that varies), n, and each metric's mean (± std over seeds).

    With `records`, a column RECORDS lists each row's record files.
    """
    if frame.empty:
        raise ValueError("no records found")
    data = frame if include_all else frame[frame["status"] == "ok"]
    if data.empty:
        raise ValueError(f"no ok records among {len(frame)} (use --all to show failed and unavailable runs)")
    keys = row_keys(data, by)
    if SOURCE in data.columns and (data[SOURCE] == "reference").any():
        keys.append(SOURCE)  # a reference row says so, and is never averaged with the records read
    data = data.assign(**{m: float("nan") for m in metrics if resolve_column(data, m) not in data.columns})
    table = aggregate(data.rename(columns={resolve_column(data, m): m for m in metrics}), keys, metrics)
    if include_all:
        table.insert(0, "status", row_statuses(data, keys))
    if records:
        table[RECORDS] = row_values(data, keys, RECORD)
    table.index.names = [c.removeprefix("cfg.") for c in keys]
    return table


def tab4(frame: pd.DataFrame, records: bool = False) -> pd.DataFrame:
    """Tab. 4 of the paper: per sequence, detector and tracker, frames and implausible detections.

    With `records`, a column RECORDS lists each row's record files.
    """
    ok = frame[frame["status"] == "ok"]
    per_sequence = [{k: v for k, v in row.items() if "@" in str(k) and pd.notna(v)} for _, row in ok.iterrows()]
    has = pd.Series([bool(p) for p in per_sequence], index=ok.index, dtype=bool)
    if not has.any():
        raise ValueError("no ok records of sequences (run e.g. python -m benchbench dataset=synthetic_sequences)")
    keys = honest_by(ok[has], ["detector", "tracker"])
    carried = keys + [RECORD] if records else keys
    tables = [implausibility_table(values).reset_index().assign(**{c: row[c] for c in carried})
              for (_, row), values in zip(ok.iterrows(), per_sequence) if values]
    rows = pd.concat(tables)
    metrics = [c for c in rows.columns if c != "sequence" and c not in carried]
    table = aggregate(rows, ["sequence"] + keys, metrics)
    if records:
        table[RECORDS] = row_values(rows, ["sequence"] + keys, RECORD)
    table.index.names = [c.removeprefix("cfg.") for c in table.index.names]
    return table
