"""Reference rows: the shipped reference records stand in for runs that were unavailable here.

A detector whose weights a machine lacks (PoseResNet and BlazePose do not fit in the package) is
recorded `unavailable`; the report then shows the reference benchmark's record of the same
detector on the same data, marked `reference` in the `source` column, instead of nothing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from benchbench.core.config import option_defaults
from benchbench.report.grouping import NO_EFFECT

SOURCE = "source"
"""Column naming where a row's records come from: 'reference' (shipped) or 'records' (the folders read)."""
MATCHED = ("detector", "tracker", "corruption", "backend", "dataset", "roi")
"""What a reference record must share with an unavailable run, besides the dataset options."""


def reference_dir() -> Path:
    """The folder of the reference records shipped with benchbench."""
    import benchbench_reference

    return Path(benchbench_reference.__file__).resolve().parent


def canonical(value: object) -> str:
    """A value as text that is the same for 5, 5.0 and numpy's 5 (a column with gaps holds floats)."""
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        return repr(float(value))
    return repr(value)


def _missing(value: object) -> bool:
    """Whether a record has no value for an option (it was written before the option existed)."""
    return value is None or (isinstance(value, float) and np.isnan(value))


def as_written(value: object, column: str, defaults: dict[str, object]) -> str:
    """A record's canonical value of a cfg.dataset.<option> column: the option's default where the record has
    none (it was written before the option existed); 'unset' for an option the dataset does not have."""
    if not _missing(value):
        return canonical(value)
    option = column.removeprefix("cfg.dataset.")
    return canonical(defaults[option]) if option in defaults else "unset"


def same_data(run: pd.Series, reference: pd.DataFrame, matched: tuple[str, ...] = MATCHED) -> pd.Series:
    """Which reference rows share the run's `matched` axes and dataset options (its record limit aside).

    A record without a value for an option was written before the option existed, so at its default.
    """
    match = pd.Series(True, index=reference.index)
    defaults = option_defaults("dataset", str(run.get("dataset")))
    for column in [*matched, *(c for c in run.index if c.startswith("cfg.dataset."))]:
        if column in run.index and not column.startswith(NO_EFFECT):
            values = reference[column] if column in reference.columns else pd.Series(None, index=reference.index)
            written = values.astype(object).map(lambda v, c=column: as_written(v, c, defaults))
            match &= written == as_written(run[column], column, defaults)
    return match


def reference_for(run: pd.Series, candidates: pd.DataFrame) -> pd.DataFrame:
    """The reference records of an unavailable run: those of its detector on the same data under its tracker,
    else under any tracker (the reference benchmark runs the baselines with tracker=none); each row keeps its
    own tracker, so that what it shows is what was measured."""
    same = candidates[same_data(run, candidates)]
    if same.empty:
        same = candidates[same_data(run, candidates, tuple(a for a in MATCHED if a != "tracker"))]
    return same


def with_reference_rows(frame: pd.DataFrame, reference: pd.DataFrame) -> pd.DataFrame:
    """`frame` plus the ok `reference` records of every unavailable run whose detector has no ok record there.

    Rows get a SOURCE column when any are added; a reference record already among `frame` is not repeated.
    """
    if frame.empty or reference.empty or "detector" not in frame.columns:
        return frame
    ok_detectors = set(frame.loc[frame["status"] == "ok", "detector"])
    wanted = frame[(frame["status"] == "unavailable") & ~frame["detector"].isin(ok_detectors)]
    candidates = reference[(reference["status"] == "ok") & ~reference["key"].isin(set(frame["key"]))]
    picked = [reference_for(run, candidates) for _, run in wanted.iterrows()]
    added = pd.concat(picked).drop_duplicates("key") if picked else candidates.iloc[:0]
    if added.empty:
        return frame
    return pd.concat([frame.assign(**{SOURCE: "records"}), added.assign(**{SOURCE: "reference"})], ignore_index=True)
