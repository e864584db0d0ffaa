"""A table as a LaTeX float to paste into a paper: booktabs rules, readable headers, numbers right-aligned."""

from __future__ import annotations

import pandas as pd

from benchbench.report.cells import MISSING, Cells, format_cells
from benchbench.report.columns import column_spec, latex_escape

PACKAGES: tuple[str, ...] = ("booktabs", "graphicx")
"""The packages every generated table needs: booktabs for the rules, graphicx to shrink a part wider than the page."""
PAGE_CHARS = 100
"""Characters of \\small text (with column gaps) across a two-column paper's full width: a wider table is split
into parts with the same rows."""
COLUMN_CHARS = 48
"""Characters that fit one column of a two-column paper; wider tables are set in table*."""


def _cell(text: str, bold: bool) -> str:
    """One value cell in LaTeX: the dash for missing, ± in math, the best in bold."""
    shown = "--" if text == MISSING else latex_escape(text)
    return f"\\textbf{{{shown}}}" if bold else shown


def _tabular(cells: Cells, part: list[int]) -> list[str]:
    """The lines of one tabular holding the row keys and the value columns at the positions in `part`."""
    keys = len(cells.index_names)
    spec = "l" * keys + "".join("r" if cells.numeric[j] else "l" for j in part)
    header = [latex_escape(n) for n in cells.index_names] + [column_spec(cells.columns[j]).latex for j in part]
    lines = [f"\\begin{{tabular}}{{{spec}}}", "\\toprule", " & ".join(header) + " \\\\", "\\midrule"]
    previous = None
    for row_keys, texts, marks in zip(cells.index, cells.values, cells.best):
        shown_keys = [latex_escape(k) if k != MISSING else "--" for k in row_keys]
        if keys > 1 and previous is not None:
            if row_keys[0] == previous:
                shown_keys[0] = ""  # the first key is written once per block of rows that share it
            else:
                lines.append("\\addlinespace")
        previous = row_keys[0] if keys else None
        lines.append(" & ".join(shown_keys + [_cell(texts[j], marks[j]) for j in part]) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}"]
    return lines


def _widths(cells: Cells) -> tuple[int, list[int]]:
    """Estimated characters of the row keys together, and of each value column, gaps included."""
    def width(header: str, texts: list[str]) -> int:
        return max([len(header), *map(len, texts)]) + 2

    keys = sum(width(name, [row[k] for row in cells.index]) for k, name in enumerate(cells.index_names))
    values = [width(column_spec(c).text, [row[j] for row in cells.values]) for j, c in enumerate(cells.columns)]
    return keys, values


def _parts(keys: int, values: list[int]) -> list[list[int]]:
    """Value column positions in consecutive parts, each as wide as the page allows (at least one column)."""
    parts: list[list[int]] = [[]]
    used = keys
    for j, width in enumerate(values):
        if parts[-1] and used + width > PAGE_CHARS:
            parts.append([])
            used = keys
        parts[-1].append(j)
        used += width
    return parts


def to_latex(table: pd.DataFrame, best_within: str | None = None) -> str:
    """The table as a table float (table* when wider than a paper's column), split into parts that fit the page."""
    cells = format_cells(table, best_within)
    keys, values = _widths(cells)
    parts = _parts(keys, values)
    wide = max(keys + sum(values[j] for j in part) for part in parts) > COLUMN_CHARS
    float_name = "table*" if wide else "table"
    lines = [f"% Needs \\usepackage{{{','.join(PACKAGES)}}}.",
             "% Written by python -m benchbench.report; bold: the best value of a column.",
             f"\\begin{{{float_name}}}[t]", "\\centering", "\\small"]
    for k, part in enumerate(parts):
        if k:
            lines += ["", "\\medskip"]
        # shrunk only where the row keys alone, or the estimate, leave it wider than the page
        lines += ["\\resizebox{\\ifdim\\width>\\linewidth\\linewidth\\else\\width\\fi}{!}{%",
                  *_tabular(cells, part), "}"]
    lines.append(f"\\end{{{float_name}}}")
    return "\n".join(lines) + "\n"
