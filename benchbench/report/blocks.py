"""Rows of the same data: which row keys name the data, the blocks of comparable rows, and the keys that vary."""

from __future__ import annotations

from typing import Sequence

import pandas as pd

from benchbench.report.text import key_text

DATA_KEYS: tuple[str, ...] = ("dataset", "corruption", "limit", "data")
"""Row keys that say which samples a row was measured on (besides the dataset.* and corruption.* options);
`data` is a table's one key naming them all."""


def _data_rank(name: str) -> int | None:
    """Where a row key naming the data goes among them (dataset, its options, corruption, its options, limit);
    None for a key that does not name the data."""
    bare = name.removeprefix("cfg.")
    axis, _, option = bare.partition(".")
    if axis in DATA_KEYS:
        return 2 * DATA_KEYS.index(axis) + bool(option)
    return None


def is_data_key(name: str) -> bool:
    """True for a row key naming the data: the dataset, the corruption, their options and the sample limit."""
    return _data_rank(name) is not None


def data_first(keys: Sequence[str]) -> list[str]:
    """The row keys with those naming the data first, so that rows of one data lie together."""
    data = sorted((k for k in keys if is_data_key(k)), key=lambda k: _data_rank(k) or 0)
    return data + [k for k in keys if not is_data_key(k)]


def index_frame(table: pd.DataFrame) -> pd.DataFrame:
    """The table's row keys as columns of text, one row per table row (no columns for an unnamed index)."""
    names = [n for n in table.index.names if n is not None]
    if not names:
        return pd.DataFrame(index=pd.RangeIndex(len(table)))
    flat = table.index.to_frame(index=False)[names]
    return flat.apply(lambda column: column.map(key_text)).set_axis(pd.RangeIndex(len(table)))


def varying_keys(table: pd.DataFrame) -> list[str]:
    """The row keys that take more than one value among the rows, in their order."""
    keys = index_frame(table)
    return [n for n in keys.columns if keys[n].nunique() > 1]


def constant_keys(table: pd.DataFrame) -> dict[str, str]:
    """The row keys that are the same in every row, with that value as text."""
    keys = index_frame(table)
    return {n: keys[n].iloc[0] for n in keys.columns if keys[n].nunique() == 1}


def block_labels(table: pd.DataFrame, within: Sequence[str] = ()) -> pd.Series:
    """Per row (by position), a label shared by the rows measured on the same data (and the same `within` keys)."""
    keys = index_frame(table)
    names = [n for n in keys.columns if is_data_key(n) or n in within]
    if not names:
        return pd.Series("", index=keys.index)
    return keys[names].apply(lambda row: ", ".join(f"{n}={v}" for n, v in row.items()), axis=1)
