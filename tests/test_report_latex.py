"""LaTeX tables a paper takes unchanged: one booktabs tabular in one font size, readable escaped headers, and
pdflatex sets them inside the page of a two-column article (checked on the page pdftoppm draws)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from benchbench.records.table import load_records
from benchbench.report.cli import main
from benchbench.report.latex import PAGE_PT, to_latex
from benchbench.report.tables import make_table

REPO = Path(__file__).resolve().parents[1]
RECORDS = REPO / "results" / "records"
TABLES = ("metrics", "tab4", "tab5", "precision")
PAPER = ("fig9_bins", "fig13_bins", "tab4_delta", "tab4", "tab5")
"""The paper's tables that must fit the page as they are, shrunk by nothing."""
SIZES = ("\\small", "\\footnotesize", "\\scriptsize", "\\tiny")
needs_pdflatex = pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex not installed (apt-get "
                                    "install texlive-latex-base texlive-latex-recommended; .ci/run installs it)")
needs_pdftoppm = pytest.mark.skipif(shutil.which("pdftoppm") is None,
                                    reason="pdftoppm not installed (apt-get install poppler-utils)")


@pytest.fixture(scope="module")
def reference_tables(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Every table the report writes from the committed reference records, failed runs included."""
    out = tmp_path_factory.mktemp("report")
    for table in TABLES:
        assert main([str(RECORDS), "--table", table, "--all", "--no-figures", "--out", str(out)]) == 0
    return sorted(out.glob("*.tex"))


@pytest.fixture(scope="module")
def paper_tables(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The paper's tables as --paper writes them from the committed results, by stem."""
    out = tmp_path_factory.mktemp("paper")
    assert main([str(REPO / "results"), "--paper", "--no-figures", "--out", str(out)]) == 0
    return {stem: out / f"{stem}.tex" for stem in PAPER}


def compile_two_column(tex: str, folder: Path, stem: str) -> Path:
    """The table in a two-column article between paragraphs of text, compiled with pdflatex; the PDF's path."""
    packages = re.match(r"% Needs \\usepackage\{([^}]*)\}", tex).group(1)
    text = "Text of the paper around the table, in both columns. " * 60
    document = folder / f"{stem}_doc.tex"
    document.write_text(f"\\documentclass[twocolumn]{{article}}\n\\usepackage{{{packages}}}\n"
                        f"\\begin{{document}}\n{text}\n\n{tex}\n{text}\n\\end{{document}}\n")
    result = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", document.name],
                            cwd=folder, capture_output=True, text=True, timeout=60)
    # an overfull box: the table runs over its column or the page
    errors = [line for line in result.stdout.splitlines() if line.startswith(("!", "Overfull \\hbox"))]
    assert result.returncode == 0 and not errors, f"{stem}: {errors or result.stdout[-2000:]}"
    return document.with_suffix(".pdf")


def test_tables_use_booktabs_rules_only(reference_tables: list[Path]) -> None:
    assert len(reference_tables) == len(TABLES)
    for path in reference_tables:
        tex = path.read_text()
        assert tex.startswith("% Needs \\usepackage{booktabs,graphicx}."), path.name
        assert all(rule in tex for rule in ("\\toprule", "\\midrule", "\\bottomrule")), path.name
        assert not re.search(r"\\(hline|cline|multirow)", tex), path.name
        assert tex.count("\\begin{tabular}") == 1, path.name  # one table, never parts repeating the keys


def test_headers_are_readable_names_are_escaped_numbers_right_aligned() -> None:
    frame = load_records([RECORDS])
    table = make_table(frame, None, ["bin_0_1.P_w", "disp_rmse_mm", "latency_ms.p50"])
    tex = to_latex(table)
    assert all(f"& {label}" in tex for label in ("P$_w$ 0--1 px (\\%)", "D RMSE (mm)", "latency p50 (ms)"))
    assert "template\\_line" in tex and "template_line" not in tex
    spec = re.search(r"\\begin\{tabular\}\{(\w+)\}", tex).group(1)
    assert spec.endswith("rrrr")  # samples and three numbers; n is 1 in every row and named in the caption
    assert "Every row: n=1." in tex
    # the best share of P_w on the clean test stills in bold, with the column's one decimal
    clean = table.xs(("synthetic_stills", 0, "none"), level=("dataset", "dataset.swing_shifts", "corruption"))
    assert f"\\textbf{{{100 * clean['bin_0_1.P_w'].max():.1f}}}" in tex


def test_a_key_every_row_shares_is_named_in_the_caption_and_the_first_heads_its_blocks() -> None:
    table = pd.DataFrame({"bin_0_1.P_w": [0.5, 0.25, 0.4, 0.3]},
                         index=pd.MultiIndex.from_tuples([("none", "a_1", "x"), ("none", "b", "x"),
                                                          ("fog", "a_1", "x"), ("fog", "b", "x")],
                                                         names=["corruption", "detector", "tracker"]))
    tex = to_latex(table, caption="Shares.")
    assert "\\caption{Shares. Every row: tracker=x." in tex and "tracker &" not in tex
    assert "\\multicolumn{2}{l}{\\emph{none}}" in tex and "\\multicolumn{2}{l}{\\emph{fog}}" in tex
    # the best within each corruption: 50% where there is none, 40% under fog
    assert "\\textbf{50.0}" in tex and "\\textbf{40.0}" in tex and "\\textbf{30.0}" not in tex
    assert "\\begin{table}[t]" in tex  # narrow: one column of the paper


def test_wide_tables_take_both_columns_in_a_smaller_size() -> None:
    wide = pd.DataFrame({f"bin_0_1.P_w{k}": [0.5, 0.25] for k in range(12)},
                        index=pd.Index(["a_1", "b"], name="detector"))
    tex = to_latex(wide)
    assert tex.count("\\begin{tabular}") == 1 and "\\begin{table*}" in tex
    assert sum(tex.count(f"{size}\n") for size in SIZES) == 1


def test_the_paper_tables_are_one_tabular_in_one_size_rows_by_detector(paper_tables: dict[str, Path]) -> None:
    for stem, path in paper_tables.items():
        tex = path.read_text()
        assert tex.count("\\begin{tabular}") == 1 and "\\resizebox" not in tex, stem
        assert sum(tex.count(f"{size}\n") for size in SIZES) == 1, stem  # one size for the whole table
        assert "/" not in tex.split("\\begin{tabular}")[1], stem  # no file paths among the cells
    fig9 = paper_tables["fig9_bins"].read_text()
    header = fig9.split("\\midrule")[0]
    assert header.count("0--1 px") == 2 and "\\multicolumn{4}{c}{P$_w$ x-error (\\%)}" in header
    body = fig9.split("\\midrule")[1].split("\\bottomrule")[0]
    # one block per detector, a row per refiner in it (the paper's detectors alone, and the refined pipelines)
    detectors = re.findall(r"\\emph\{([^}]*)\}", body)
    assert detectors == ["blazepose", "lightpointnet", "lightpointnet\\_clean", "lightpointnet\\_skip", "poseresnet",
                         "receptionnet", "template\\_line"]
    assert [line.split(" & ")[0] for line in body.strip().splitlines() if " & " in line].count("patch") == 2
    assert "corruption=none, tracker=none" in fig9 and "samples=767" in fig9  # all full test split


@needs_pdflatex
def test_every_generated_table_compiles_in_a_two_column_article(reference_tables: list[Path],
                                                                 paper_tables: dict[str, Path],
                                                                 tmp_path: Path) -> None:
    for path in [*reference_tables, *paper_tables.values()]:
        assert compile_two_column(path.read_text(), tmp_path, f"{path.parent.name}_{path.stem}").exists()


def ink_columns(pdf: Path, dpi: int = 72) -> list[tuple[int, int]]:
    """Per page drawn by pdftoppm at `dpi`, the leftmost and rightmost column of pixels with ink, in points."""
    subprocess.run(["pdftoppm", "-gray", "-r", str(dpi), "-png", pdf.name, pdf.stem], cwd=pdf.parent,
                   check=True, timeout=60)
    spans = []
    for page in sorted(pdf.parent.glob(f"{pdf.stem}-*.png")):
        ink = np.flatnonzero((np.asarray(Image.open(page).convert("L")) < 128).any(axis=0))
        spans.append((int(ink[0] * 72 / dpi), int(ink[-1] * 72 / dpi)))
    return spans


@needs_pdflatex
@needs_pdftoppm
def test_the_paper_tables_stay_inside_the_text_on_the_page(paper_tables: dict[str, Path], tmp_path: Path) -> None:
    """Drawn by pdftoppm, a page holding a table has no ink outside the text block of the paper's two columns."""
    margin = (612 - PAGE_PT) / 2  # article centres its text on a US letter page (612 pt wide)
    for stem, path in paper_tables.items():
        spans = ink_columns(compile_two_column(path.read_text(), tmp_path, stem))
        assert spans, stem
        for left, right in spans:
            assert margin - 2 <= left and right <= 612 - margin + 2, (stem, left, right)
