"""LaTeX tables a paper takes unchanged: booktabs rules only, readable escaped headers, and pdflatex compiles them."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest

from benchbench.report.latex import to_latex
from benchbench.report.tables import load_records, main, make_table

RECORDS = Path(__file__).resolve().parents[1] / "results" / "records"
TABLES = ("metrics", "tab4", "tab5", "precision")


@pytest.fixture(scope="module")
def reference_tables(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Every table the report writes from the committed reference records, failed runs included."""
    out = tmp_path_factory.mktemp("report")
    for table in TABLES:
        assert main([str(RECORDS), "--table", table, "--all", "--no-figures", "--out", str(out)]) == 0
    return sorted(out.glob("*.tex"))


def test_tables_use_booktabs_rules_only(reference_tables: list[Path]) -> None:
    assert len(reference_tables) == len(TABLES)
    for path in reference_tables:
        tex = path.read_text()
        assert tex.startswith("% Needs \\usepackage{booktabs,graphicx}."), path.name
        assert all(rule in tex for rule in ("\\toprule", "\\midrule", "\\bottomrule")), path.name
        assert not re.search(r"\\(hline|cline|multirow)", tex), path.name


def test_headers_are_readable_names_are_escaped_numbers_right_aligned() -> None:
    frame = load_records([RECORDS])
    table = make_table(frame, None, ["bin_0_1.P_w", "disp_rmse_mm", "latency_ms.p50"])
    tex = to_latex(table)
    assert all(f"& {label}" in tex for label in ("P$_w$ 0--1 px (\\%)", "D RMSE (mm)", "latency p50 (ms)"))
    assert "template\\_line" in tex and "template_line" not in tex
    specs = re.findall(r"\\begin\{tabular\}\{(\w+)\}", tex)
    keys = len(table.index.names)
    assert "".join(spec[keys:] for spec in specs) == "rrrrr"  # n, samples and three numbers, in parts
    # the best share of P_w in bold, with the column's one decimal
    best = f"{100 * table['bin_0_1.P_w'].max():.1f}"
    assert f"\\textbf{{{best}}}" in tex


def test_wide_tables_are_split_into_parts_in_table_star() -> None:
    table = pd.DataFrame({f"bin_0_1.P_w{k}": [0.5, 0.25] for k in range(12)},
                         index=pd.Index(["a_1", "b"], name="detector"))
    tex = to_latex(table)
    assert tex.count("\\begin{tabular}") == 2 and "\\begin{table*}" in tex
    assert to_latex(table.iloc[:, :2]).count("\\begin{table}[t]") == 1  # narrow: one column of a paper


@pytest.mark.skipif(shutil.which("pdflatex") is None,
                    reason="pdflatex not installed (apt-get install texlive-latex-base texlive-latex-recommended)")
def test_every_generated_table_compiles_with_pdflatex(reference_tables: list[Path], tmp_path: Path) -> None:
    for path in reference_tables:
        tex = path.read_text()
        packages = re.match(r"% Needs \\usepackage\{([^}]*)\}", tex).group(1)
        document = tmp_path / f"{path.stem}_doc.tex"
        document.write_text(f"\\documentclass{{article}}\n\\usepackage{{{packages}}}\n"
                            f"\\begin{{document}}\n{tex}\\end{{document}}\n")
        result = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", document.name],
                                cwd=tmp_path, capture_output=True, text=True, timeout=60)
        # an overfull box: the table runs off the page
        errors = [line for line in result.stdout.splitlines() if line.startswith(("!", "Overfull \\hbox"))]
        assert result.returncode == 0 and not errors, f"{path.name}: {errors or result.stdout[-2000:]}"
        assert (tmp_path / f"{path.stem}_doc.pdf").exists()
