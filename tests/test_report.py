"""Report tables from records: rows by axes or options, averaged, missing values never zero."""

import pandas as pd
import pytest

from benchbench.report.tables import load_records, main, make_table
from benchbench.run.records import record_path, write_record


def write(out, key, status="ok", detector="a", severity=1, **metrics):
    """One record with the given axes and metrics."""
    record = {
        "key": key,
        "status": status,
        "axes": {"detector": detector, "tracker": "none", "corruption": "fog"},
        "config": {"corruption": {"name": "fog", "severity": severity}},
        "metrics": metrics,
    }
    if status != "ok":
        record["error"] = "boom"
    write_record(record_path(out, key), record)


@pytest.fixture
def results(tmp_path):
    write(tmp_path, "k1", detector="a", severity=1, **{"bin_0_1.mean3": 0.8, "params": 10.0})
    write(tmp_path, "k2", detector="a", severity=1, **{"bin_0_1.mean3": 0.6, "params": 10.0})
    write(tmp_path, "k3", detector="b", severity=3, **{"bin_0_1.mean3": 0.5})
    write(tmp_path, "k4", status="failed", detector="c")
    return tmp_path


def test_rows_are_averaged_and_missing_stays_missing(results):
    table = make_table(load_records([results]), ["detector"], ["bin_0_1.mean3", "params", "macs"])
    assert list(table.index) == ["a", "b"]  # the failed run is left out
    assert table.loc["a", "bin_0_1.mean3"] == pytest.approx(0.7)
    assert pd.isna(table.loc["b", "params"])
    assert table["macs"].isna().all()


def test_rows_by_config_option(results):
    table = make_table(load_records([results]), ["corruption.severity"], ["bin_0_1.mean3"])
    assert table.loc[3, "bin_0_1.mean3"] == 0.5


def test_all_shows_failed_runs_with_status(results):
    table = make_table(load_records([results]), ["detector"], ["bin_0_1.mean3"], include_all=True)
    assert table.loc["c", "status"] == "failed"
    assert pd.isna(table.loc["c", "bin_0_1.mean3"])


def test_unknown_row_key_is_a_clear_error(results):
    with pytest.raises(ValueError, match="--by nosuchthing"):
        make_table(load_records([results]), ["nosuchthing"], ["params"])


def test_command_writes_markdown_latex_csv_and_figure(results, capsys):
    out = results / "rep"
    assert main([str(results), "--by", "detector", "--metrics", "bin_0_1.mean3,params", "--out", str(out)]) == 0
    markdown = (out / "table.md").read_text()
    assert "| detector" in markdown and "–" in markdown  # b has no params
    assert "\\begin{tabular}" in (out / "table.tex").read_text()
    csv = pd.read_csv(out / "table.csv")
    assert csv["params"].isna().tolist() == [False, True]
    assert "wrote" in capsys.readouterr().out


def test_bins_figure_is_written_when_bins_exist(tmp_path):
    write(tmp_path, "k1", **{f"{b}.mean3": v for b, v in zip(("bin_0_1", "bin_1_5", "bin_5_20", "bin_gt_20"), (0.7, 0.2, 0.05, 0.05))})
    assert main([str(tmp_path)]) == 0
    png = tmp_path / "report" / "bins_mean3.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_no_records_is_a_clear_error(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert "no records found" in capsys.readouterr().err


def test_tab4_rows_per_sequence_detector_and_tracker(tmp_path):
    per_sequence = {"n_frames@Italy_curve": 200.0, "implausible_rate@Italy_curve": 0.1,
                    "implausible_rate.rule1@Italy_curve": 0.05, "n_frames@Italy_switch": 50.0,
                    "implausible_rate@Italy_switch": 0.2}
    write(tmp_path, "k1", detector="lightpointnet", **per_sequence)
    write(tmp_path, "k2", detector="template_line", **{k: v * 2 if "rate" in k else v for k, v in per_sequence.items()})
    assert main([str(tmp_path), "--table", "tab4"]) == 0
    table = pd.read_csv(tmp_path / "report" / "tab4.csv")
    assert table[["sequence", "detector"]].values.tolist() == [
        ["Italy_curve", "lightpointnet"], ["Italy_curve", "template_line"],
        ["Italy_switch", "lightpointnet"], ["Italy_switch", "template_line"],
    ]
    assert table["implausible_rate"].tolist() == [0.1, 0.2, 0.2, 0.4]
    assert table["n_frames"].tolist() == [200, 200, 50, 50]
    assert pd.isna(table.loc[2, "implausible_rate.rule1"])  # not in the record: missing, not zero


def test_tab4_without_sequences_is_a_clear_error(results, capsys):
    assert main([str(results), "--table", "tab4"]) == 2
    assert "no ok records of sequences" in capsys.readouterr().err
