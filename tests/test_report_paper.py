"""--paper: every table and figure of the paper from the committed records, with paper values beside measured ones."""

from pathlib import Path

import pandas as pd

from benchbench.report.paper import PAPER_VALUES, write_paper
from benchbench.report.cli import main

RESULTS = Path(__file__).resolve().parents[1] / "results"


def test_paper_writes_every_table_and_sets_paper_values_beside_measured_ones(tmp_path, capsys):
    assert main([str(RESULTS), "--paper", "--out", str(tmp_path)]) == 0
    progress = capsys.readouterr().err  # nothing long is silent: bars for the records and the tables
    assert "reading records" in progress and "writing tables" in progress and "6/6" in progress
    summary = (tmp_path / "paper.md").read_text()
    for title in ("## Fig. 9", "## Fig. 13", "## Fig. 13 (a) against (b)", "## Tab. 4", "## Tab. 5", "## Precision"):
        assert title in summary
    assert "no records for" not in summary
    # a measured value and the paper's in one row
    assert "| parameters | detector=lightpointnet | 2.86 M | 2.86 M (paper) | Tab. 5 |" in summary
    assert any("lightpointnet" in line and "%" in line.split("|")[3] and "≈ 70% (paper)" in line
               for line in summary.splitlines())
    assert "| – | – |" in summary  # rows the paper gives no value for
    for stem in ("fig9_bins", "fig13_bins", "fig13ab", "tab4_delta", "tab4", "tab5", "precision"):
        for suffix in (".md", ".tex", ".csv"):
            assert (tmp_path / f"{stem}{suffix}").stat().st_size > 0
    for figure in ("fig9_bins_P_w", "fig13_bins_mean3"):
        for suffix in (".pdf", ".svg", ".png"):
            assert (tmp_path / f"{figure}{suffix}").stat().st_size > 0
    assert set(PAPER_VALUES) and all(v["value"] in summary for v in PAPER_VALUES.values())
    # Tab. 4 leads with ΔD, and each sequence and detector starts with the detector's own points (tracker none)
    assert summary.index("tab4_delta.md") < summary.index("`tab4.md`")
    tab4 = pd.read_csv(tmp_path / "tab4_delta.csv")
    assert list(tab4.columns[3:]) == ["disp_drmse_mm", "disp_bias_mm", "disp_gain", "disp_gain.ci", "gain_measured",
                                     "disp_jitter_mm"]
    assert set(tab4["gain_measured"].dropna()) <= {"yes", "no"}
    assert tab4["disp_drmse_mm"].notna().any()
    firsts = tab4.groupby(["sequence", "pipeline"], sort=False)["tracker"].first()
    assert "lightpointnet_skip+patch" in set(tab4["pipeline"])
    assert set(firsts) == {"none"}
    # Fig. 13 (a) against (b): the clean-trained network loses more to the corruptions than the augmented one
    trainings = pd.read_csv(tmp_path / "fig13ab.csv").set_index("detector")
    drop = trainings["Δ bin_0_1.mean3"]
    assert drop["lightpointnet_clean"] < drop["lightpointnet"] < 0


def test_missing_records_are_named_not_a_crash(tmp_path):
    (tmp_path / "results" / "records").mkdir(parents=True)
    summary = write_paper([tmp_path / "results"], tmp_path / "out").read_text()
    for table in ("Fig. 9", "Fig. 13", "Tab. 4", "Tab. 5", "the precision table"):
        assert f"no records for {table}" in summary
