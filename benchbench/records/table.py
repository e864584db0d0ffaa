"""Every record under some folders as one pandas table: one row per run, axes, config options and metrics as columns."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Iterable

import pandas as pd
from tqdm import tqdm

from benchbench.records.files import iter_record_files, read_record
from benchbench.records.record import RunRecord

RECORD = "record"
"""Column of the records table holding the file each record was read from."""


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts as one level of dot-separated keys."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def record_row(record: RunRecord) -> dict[str, Any]:
    """One record as one flat row: axes by name, status, metrics by their names, config under cfg."""
    row: dict[str, Any] = {"key": record.key, "status": record.status, "error": record.error}
    # a record written before the refiner axis existed ran the detector's points as they were
    row.update({"refiner": "none", **record.axes})
    row.update(flatten(record.config, "cfg."))
    row.update(record.metrics)
    row["finished"] = record.finished
    return row


def load_records(paths: Iterable[str | Path], progress: bool = False) -> pd.DataFrame:
    """Every record under the given files or folders as one DataFrame, one row per record, its file under RECORD.

    Files that are not records are named on stderr and left out; with `progress`, a bar on stderr counts the files read.
    """
    files = iter_record_files(paths)
    rows, bad = [], []
    for path in tqdm(files, desc="reading records", unit="record", disable=not progress, file=sys.stderr):
        try:
            rows.append({**record_row(read_record(path)), RECORD: str(path)})
        except ValueError as exc:
            bad.append(str(exc))
    if bad:
        print("benchbench: skipped files that are not records:\n  " + "\n  ".join(bad), file=sys.stderr)
    return pd.DataFrame(rows)
