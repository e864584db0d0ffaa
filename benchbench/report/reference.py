"""Reference rows: the shipped reference records stand in for runs that were unavailable here.

A detector whose weights a machine lacks (PoseResNet and BlazePose do not fit in the package) is
recorded `unavailable`; the report then shows the reference benchmark's record of the same
detector on the same data, marked `reference` in the `source` column, instead of nothing.
"""

from __future__ import annotations

from dataclasses import MISSING, fields
from pathlib import Path

import numpy as np
import pandas as pd

from benchbench.core.registry import PluginError, get_plugin_class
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


def dataset_defaults(name: object) -> dict[str, str]:
    """The canonical default of each option of a dataset plugin, by its cfg.dataset.<option> column; {} if unknown."""
    try:
        config = get_plugin_class("dataset", str(name)).Config
    except PluginError:  # a plugin not installed here: its records match on the values they hold
        return {}
    out = {}
    for option in fields(config):
        default = option.default if option.default_factory is MISSING else option.default_factory()
        if default is not MISSING:
            out[f"cfg.dataset.{option.name}"] = canonical(default)
    return out


def same_data(run: pd.Series, reference: pd.DataFrame) -> pd.Series:
    """Which reference rows share the run's axes and dataset options (its record limit aside).

    A record without a value for an option was written before the option existed, so at its default.
    """
    match = pd.Series(True, index=reference.index)
    defaults = dataset_defaults(run.get("dataset"))
    for column in [*MATCHED, *(c for c in run.index if c.startswith("cfg.dataset."))]:
        if column in run.index and not column.startswith(NO_EFFECT):
            def written(value: object, column: str = column) -> str:
                # an option the plugin does not have (another dataset's) is unset in both
                return defaults.get(column, "unset") if _missing(value) else canonical(value)

            values = reference[column] if column in reference.columns else pd.Series(None, index=reference.index)
            match &= values.astype(object).map(written) == written(run[column])
    return match


def with_reference_rows(frame: pd.DataFrame, reference: pd.DataFrame) -> pd.DataFrame:
    """`frame` plus the ok `reference` records of every unavailable run whose detector has no ok record there.

    Rows get a SOURCE column when any are added; a reference record already among `frame` is not repeated.
    """
    if frame.empty or reference.empty or "detector" not in frame.columns:
        return frame
    ok_detectors = set(frame.loc[frame["status"] == "ok", "detector"])
    wanted = frame[(frame["status"] == "unavailable") & ~frame["detector"].isin(ok_detectors)]
    candidates = reference[(reference["status"] == "ok") & ~reference["key"].isin(set(frame["key"]))]
    picked = [candidates[same_data(run, candidates)] for _, run in wanted.iterrows()]
    added = pd.concat(picked).drop_duplicates("key") if picked else candidates.iloc[:0]
    if added.empty:
        return frame
    return pd.concat([frame.assign(**{SOURCE: "records"}), added.assign(**{SOURCE: "reference"})], ignore_index=True)
