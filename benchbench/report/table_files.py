"""A report table written as Markdown, LaTeX and CSV."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from benchbench.report.cells import to_markdown
from benchbench.report.latex import to_latex


def write_tables(table: pd.DataFrame, out_dir: Path, stem: str = "table", best_within: str | None = None,
                 caption: str | None = None) -> list[Path]:
    """The table as Markdown and LaTeX (readable, rounded, best in bold, the float's caption beginning with
    `caption`) and CSV (raw); missing never zero."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{stem}.md", out_dir / f"{stem}.tex", out_dir / f"{stem}.csv"]
    paths[0].write_text(to_markdown(table, best_within) + "\n")
    paths[1].write_text(to_latex(table, best_within, caption))
    table.to_csv(paths[2], na_rep="")
    return paths
