"""A table's cells as text: values scaled to their unit, fixed decimals per column, mean ± std, the best marked."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from benchbench.report.blocks import block_labels
from benchbench.report.columns import HIGH, column_spec
from benchbench.report.grouping import STD
from benchbench.report.text import MISSING, is_missing, key_text


@dataclass
class Cells:
    """A table ready to be written: row keys and value cells as text, and which cells are the best."""

    index_names: list[str]
    columns: list[str]
    """Value column keys (metric names); their std columns are folded into the cells."""
    index: list[list[str]]
    values: list[list[str]]
    best: list[list[bool]]
    numeric: list[bool]


def _decimals(values: pd.Series, fixed: int | None) -> int:
    """The column's decimals: fixed, or three significant digits of its largest value."""
    if fixed is not None:
        return fixed
    largest = values.abs().max()
    return 2 if not largest or math.isnan(largest) else max(0, min(4, 2 - math.floor(math.log10(largest))))


def _numbers(column: pd.Series) -> pd.Series:
    """The numeric values of a column (text such as 'unavailable' as NaN)."""
    return pd.to_numeric(column.map(lambda v: v if isinstance(v, (int, float)) else None), errors="coerce")


def _best(rounded: pd.Series, better: str | None, blocks: pd.Series) -> list[bool]:
    """Which cells hold the best value of their block of rows, where the column has a best and values differ."""
    if better is None:
        return [False] * len(rounded)
    marks = pd.Series(False, index=rounded.index)
    for _, values in rounded.groupby(blocks.to_numpy(), sort=False):
        if values.nunique() > 1:
            marks[values.index] = values == (values.max() if better == HIGH else values.min())
    return marks.tolist()


def format_cells(table: pd.DataFrame, best_within: str | None = None) -> Cells:
    """Every cell as text, std columns folded into 'mean ± std', the best of each column among the rows of the
    same data (and the same `best_within` key): a share of other samples is not comparable."""
    flat = table.reset_index() if any(n is not None for n in table.index.names) else table
    index_names = [n for n in table.index.names if n is not None]
    columns = [c for c in table.columns if not str(c).endswith(STD)]
    values, best, numeric = [], [], []
    positions = pd.RangeIndex(len(table))
    blocks = block_labels(table, [best_within] if best_within else [])
    for column in columns:
        spec = column_spec(str(column))
        numbers = (_numbers(table[column]).astype(float) * spec.scale).set_axis(positions)
        is_numeric = numbers.notna().any()
        decimals = _decimals(numbers, spec.decimals)
        spread = (_numbers(table[column + STD]) * spec.scale).set_axis(positions) \
            if column + STD in table.columns else None
        texts = []
        for k, raw in enumerate(table[column]):
            if is_missing(raw):
                texts.append(MISSING)
            elif not is_numeric or pd.isna(numbers.iloc[k]):
                texts.append(str(raw))
            else:
                value = numbers.iloc[k]
                # a tiny negative change rounds to 0, not to '-0.00'
                text = f"{0.0 if round(value, decimals) == 0 else value:.{decimals}f}"
                if spread is not None and pd.notna(spread.iloc[k]):
                    text += f" ± {spread.iloc[k]:.{decimals}f}"
                texts.append(text)
        values.append(texts)
        best.append(_best(numbers.round(decimals), spec.better, blocks))
        numeric.append(bool(is_numeric))
    index = [[key_text(v) for v in row] for row in flat[index_names].itertuples(index=False)] if index_names \
        else [[] for _ in range(len(table))]
    return Cells(index_names, [str(c) for c in columns], index,
                 [list(r) for r in zip(*values)] if values else [[] for _ in index],
                 [list(r) for r in zip(*best)] if best else [[] for _ in index], numeric)


def to_markdown(table: pd.DataFrame, best_within: str | None = None) -> str:
    """The table in Markdown with readable headers, fixed decimals per column and the best in bold."""
    cells = format_cells(table, best_within)
    header = cells.index_names + [column_spec(c).text for c in cells.columns]
    align = [":--"] * len(cells.index_names) + ["--:" if n else ":--" for n in cells.numeric]
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|"]
    for keys, texts, marks in zip(cells.index, cells.values, cells.best):
        shown = [f"**{t}**" if m else t for t, m in zip(texts, marks)]
        lines.append("| " + " | ".join(keys + shown) + " |")
    return "\n".join(lines)
