"""A table as a LaTeX float to paste unchanged into a two-column paper: one booktabs tabular in one font size.

Row keys that every row shares are left out of the columns and named in the caption, as are `n` and
`samples` where they are the same in every row; the first key, where it repeats, heads its block of
rows instead of taking a column; neighbouring columns of one group (the bins of a point, the rules)
share a header over a \\cmidrule. The float is a `table` where it fits one column of the paper, else a
`table*`, in the largest of \\small, \\footnotesize and \\scriptsize that fits.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import pandas as pd

from benchbench.report.blocks import constant_keys
from benchbench.report.cells import MISSING, Cells, format_cells
from benchbench.report.columns import column_spec, header, latex_escape

PACKAGES: tuple[str, ...] = ("booktabs", "graphicx")
"""The packages every generated table needs: booktabs for the rules, graphicx for the last resort below."""
COLUMN_PT = 229.5
"""Width of one column of a two-column paper (article with twocolumn: \\columnwidth)."""
PAGE_PT = 469.0
"""Width of both columns (article with twocolumn: \\textwidth): the widest a table* may be."""
GAP_PT = 12.0
"""Space booktabs' tabular puts between two columns (2 \\tabcolsep)."""
FONT_SIZES: tuple[tuple[str, float], ...] = (("\\small", 5.0), ("\\footnotesize", 4.5), ("\\scriptsize", 3.9),
                                             ("\\tiny", 3.3))
"""The font sizes tried, largest first, each with the width of one character of a cell in points."""
CONSTANT_COLUMNS: tuple[str, ...] = ("n", "samples")
"""Value columns named in the caption instead where every row has the same value."""


@dataclass
class Layout:
    """What the tabular shows: the row keys in columns, the one heading blocks of rows, the value columns."""

    keys: list[int]
    block_key: int | None
    values: list[int]


def _layout(cells: Cells, hidden_keys: set[str], hidden_values: set[str]) -> Layout:
    """Which keys take columns, which heads blocks, and which value columns are shown."""
    keys = [k for k, name in enumerate(cells.index_names) if name not in hidden_keys]
    block = None
    if len(keys) > 1 and len({row[keys[0]] for row in cells.index}) < len(cells.index):
        block, keys = keys[0], keys[1:]
    return Layout(keys, block, [j for j, c in enumerate(cells.columns) if c not in hidden_values])


def _runs(cells: Cells, layout: Layout) -> list[tuple[str | None, int]]:
    """The shown value columns as runs of neighbours sharing a group: (group or None, columns)."""
    runs: list[tuple[str | None, int]] = []
    for j in layout.values:
        group = header(cells.columns[j]).group
        if runs and group is not None and runs[-1][0] == group:
            runs[-1] = (group, runs[-1][1] + 1)
        else:
            runs.append((group, 1))
    return runs


def _labels(cells: Cells, layout: Layout) -> list[tuple[str, str]]:
    """Per shown value column, its header label as (text for the width, LaTeX): under its group where it
    has neighbours of that group, else the whole label."""
    labels, columns = [], iter(layout.values)
    for group, count in _runs(cells, layout):
        for _ in range(count):
            head = header(cells.columns[next(columns)])
            labels.append((_PLAIN.sub("", head.label), head.label) if group is not None and count > 1
                          else (head.whole.text, head.whole.latex))
    return labels


def _width(cells: Cells, layout: Layout, char_pt: float) -> float:
    """Estimated width of the tabular in points at a font size whose characters are `char_pt` wide."""
    def column(head: str, texts: list[str]) -> float:
        return max([len(head), *map(len, texts)]) * char_pt + GAP_PT

    keys = sum(column(cells.index_names[k], [row[k] for row in cells.index]) for k in layout.keys)
    values = sum(column(text, [row[j] for row in cells.values])
                 for (text, _), j in zip(_labels(cells, layout), layout.values))
    return keys + values


def _cell(text: str, bold: bool) -> str:
    """One value cell in LaTeX: the dash for missing, ± in math, the best in bold."""
    shown = "--" if text == MISSING else latex_escape(text)
    return f"\\textbf{{{shown}}}" if bold else shown


def _header_lines(cells: Cells, layout: Layout) -> list[str]:
    """The header: a line of groups over \\cmidrules where neighbouring columns share one, then the labels."""
    keys = [latex_escape(cells.index_names[k]) for k in layout.keys]
    labels = keys + [latex for _, latex in _labels(cells, layout)]
    runs = _runs(cells, layout)
    if all(group is None or count == 1 for group, count in runs):
        return [" & ".join(labels) + " \\\\"]
    top, rules, column = [""] * len(keys), [], len(keys) + 1
    for group, count in runs:
        if group is not None and count > 1:
            top.append(f"\\multicolumn{{{count}}}{{c}}{{{group}}}")
            rules.append(f"\\cmidrule(lr){{{column}-{column + count - 1}}}")
        else:
            top.extend([""] * count)
        column += count
    return [" & ".join(top) + " \\\\", " ".join(rules), " & ".join(labels) + " \\\\"]


def _tabular(cells: Cells, layout: Layout) -> list[str]:
    """The lines of the one tabular: header, then the rows, each block of the block key under its heading."""
    spec = "l" * len(layout.keys) + "".join("r" if cells.numeric[j] else "l" for j in layout.values)
    width = len(layout.keys) + len(layout.values)
    lines = [f"\\begin{{tabular}}{{{spec}}}", "\\toprule", *_header_lines(cells, layout), "\\midrule"]
    previous = None
    for row_keys, texts, marks in zip(cells.index, cells.values, cells.best):
        if layout.block_key is not None and row_keys[layout.block_key] != previous:
            if previous is not None:
                lines.append("\\addlinespace")
            previous = row_keys[layout.block_key]
            lines.append(f"\\multicolumn{{{width}}}{{l}}{{\\emph{{{_key(previous)}}}}} \\\\")
        shown = [_key(row_keys[k]) for k in layout.keys]
        lines.append(" & ".join(shown + [_cell(texts[j], marks[j]) for j in layout.values]) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}"]
    return lines


def _key(text: str) -> str:
    """A row key in LaTeX: the dash for missing."""
    return "--" if text == MISSING else latex_escape(text)


def _caption(table: pd.DataFrame, cells: Cells, layout: Layout, caption: str | None) -> str:
    """The caption: the given text, then what every row shares (hidden keys, n, samples), and what bold marks."""
    shown = {cells.index_names[k] for k in layout.keys} | ({cells.index_names[layout.block_key]}
                                                             if layout.block_key is not None else set())
    shared = [f"{name}={value}" for name, value in constant_keys(table).items() if name not in shown]
    for j, column in enumerate(cells.columns):
        if j not in layout.values:
            shared.append(f"{column_spec(column).text}={cells.values[0][j]}")
    parts = [caption] if caption else []
    if shared:
        parts.append("Every row: " + ", ".join(shared) + ".")
    parts.append("Bold: the best of a column among rows of the same data.")
    return latex_escape(" ".join(parts))


def to_latex(table: pd.DataFrame, best_within: str | None = None, caption: str | None = None) -> str:
    """The table as one booktabs tabular in a table (or table*) float, in the largest font size that fits."""
    cells = format_cells(table, best_within)
    hidden_keys = set(constant_keys(table)) if len(table) > 1 else set()
    hidden_values = {c for j, c in enumerate(cells.columns) if c in CONSTANT_COLUMNS and len(table) > 1
                     and len({row[j] for row in cells.values}) == 1}
    layout = _layout(cells, hidden_keys, hidden_values)
    fits = [(size, _width(cells, layout, char_pt)) for size, char_pt in FONT_SIZES]
    size, width = next(((s, w) for s, w in fits if w <= COLUMN_PT), None) \
        or next(((s, w) for s, w in fits if w <= PAGE_PT), fits[-1])
    float_name = "table" if width <= COLUMN_PT else "table*"
    tabular = _tabular(cells, layout)
    if width > PAGE_PT:  # too wide at the smallest size: shrunk as a whole, still one size throughout
        tabular = ["\\resizebox{\\linewidth}{!}{%", *tabular, "}"]
    lines = [f"% Needs \\usepackage{{{','.join(PACKAGES)}}}.",
             "% Written by python -m benchbench.report.",
             f"\\begin{{{float_name}}}[t]", "\\centering", size,
             f"\\caption{{{_caption(table, cells, layout, caption)}}}", *tabular, f"\\end{{{float_name}}}"]
    return "\n".join(lines) + "\n"


_PLAIN = re.compile(r"\\[a-z]+|[\\${}_]")
"""LaTeX markup that takes no width of its own in a header label."""
