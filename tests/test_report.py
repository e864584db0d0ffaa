"""Report tables from records: rows by axes or options, averaged, missing values never zero."""

import pandas as pd
import pytest

from benchbench.report.cells import to_markdown
from benchbench.report.tab5 import tab5
from benchbench.records.files import record_path, write_record
from benchbench.records.record import RunRecord
from benchbench.records.table import load_records
from benchbench.report.cli import main
from benchbench.report.tables import make_table
from support.figures import assert_figure_files


def write(out, key, status="ok", detector="a", severity=1, seed=0, **metrics):
    """One record with the given axes, options and metrics."""
    record = {
        "key": key,
        "status": status,
        "axes": {"detector": detector, "tracker": "none", "corruption": "fog"},
        "config": {"corruption": {"name": "fog", "severity": severity}, "seed": seed},
        "metrics": metrics,
    }
    if status != "ok":
        record["error"] = "boom"
    write_record(record_path(out, key), RunRecord(**record))


@pytest.fixture
def results(tmp_path):
    write(tmp_path, "k1", detector="a", severity=1, seed=0, **{"bin_0_1.mean3": 0.8, "params": 10.0})
    write(tmp_path, "k2", detector="a", severity=1, seed=1, **{"bin_0_1.mean3": 0.6, "params": 10.0})
    write(tmp_path, "k3", detector="b", severity=3, **{"bin_0_1.mean3": 0.5})
    write(tmp_path, "k4", status="failed", detector="c")
    return tmp_path


def test_seeds_are_averaged_with_their_spread_and_missing_stays_missing(results):
    table = make_table(load_records([results]), ["detector"], ["bin_0_1.mean3", "params", "macs"])
    assert list(table.index) == ["a", "b"]  # the failed run is left out
    assert table["n"].tolist() == [2, 1]
    assert table.loc["a", "bin_0_1.mean3"] == pytest.approx(0.7)
    assert table.loc["a", "bin_0_1.mean3 (std)"] == pytest.approx(0.1414, abs=1e-4)
    assert "params (std)" not in table.columns  # both seeds counted the same parameters
    assert pd.isna(table.loc["b", "params"])
    assert table["macs"].isna().all()


def test_rows_by_config_option(results):
    table = make_table(load_records([results]), ["corruption.severity"], ["bin_0_1.mean3"])
    assert table.loc[3, "bin_0_1.mean3"] == 0.5


def test_all_shows_failed_runs_with_status(results):
    table = make_table(load_records([results]), ["detector"], ["bin_0_1.mean3"], include_all=True)
    assert table.loc["c", "status"] == "failed"
    assert pd.isna(table.loc["c", "bin_0_1.mean3"])


def test_default_rows_keep_apart_records_of_different_options(tmp_path):
    write(tmp_path, "s3", severity=3, **{"bin_0_1.mean3": 0.6})
    write(tmp_path, "s5", severity=5, **{"bin_0_1.mean3": 0.2})
    table = make_table(load_records([tmp_path]), None, ["bin_0_1.mean3"])
    # the keys naming the data come first, so that the rows of one data lie together
    assert table.index.names == ["corruption", "corruption.severity", "detector", "tracker"]
    assert table["bin_0_1.mean3"].tolist() == [0.6, 0.2] and table["n"].tolist() == [1, 1]


def test_a_refined_pipeline_is_a_row_of_its_own_and_a_record_before_the_refiner_axis_ran_none(tmp_path):
    write(tmp_path, "plain", **{"bin_0_1.mean3": 0.5})
    record = RunRecord(key="refined", status="ok", axes={"detector": "a", "refiner": "patch", "tracker": "none",
                                                          "corruption": "fog"},
                       config={"corruption": {"name": "fog", "severity": 1}, "seed": 0}, metrics={"bin_0_1.mean3": 0.6})
    write_record(record_path(tmp_path, "refined"), record)
    frame = load_records([tmp_path])
    assert sorted(frame["refiner"]) == ["none", "patch"]
    table = make_table(frame, None, ["bin_0_1.mean3"])
    assert "refiner" in table.index.names and table["n"].tolist() == [1, 1]
    assert sorted(table["bin_0_1.mean3"]) == [0.5, 0.6]


def test_the_best_is_marked_among_rows_of_the_same_data_only(tmp_path):
    for key, detector, severity, share in (("a3", "a", 3, 0.6), ("b3", "b", 3, 0.5),
                                           ("a5", "a", 5, 0.2), ("b5", "b", 5, 0.3)):
        write(tmp_path, key, detector=detector, severity=severity, **{"bin_0_1.mean3": share})
    markdown = to_markdown(make_table(load_records([tmp_path]), None, ["bin_0_1.mean3"]))
    rows = [line for line in markdown.splitlines() if line.startswith("| fog")]
    # one best per severity: b's 30% at severity 5 is the best there, although a's 60% at 3 is higher
    assert [("**" in row, row.split(" | ")[2]) for row in rows] == [(True, "a"), (False, "b"), (False, "a"), (True, "b")]


def test_rows_that_would_average_different_options_stop_the_report(tmp_path, capsys):
    write(tmp_path, "s3", severity=3, **{"bin_0_1.mean3": 0.6})
    write(tmp_path, "s5", severity=5, **{"bin_0_1.mean3": 0.2})
    assert main([str(tmp_path), "--by", "detector", "--no-figures"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and "differ in corruption.severity" in error


def test_samples_are_shown_where_they_differ_from_the_record_count(tmp_path):
    write(tmp_path, "k1", detector="a", **{"bin_0_1.mean3": 0.6, "n_samples": 767.0})
    write(tmp_path, "k2", detector="b", **{"bin_0_1.mean3": 0.2, "n_samples": 64.0})
    table = make_table(load_records([tmp_path]), None, ["bin_0_1.mean3"])
    assert table[["n", "samples"]].values.tolist() == [[1, 767], [1, 64]]


def test_markdown_has_readable_headers_percentages_and_the_best_in_bold(results):
    markdown = to_markdown(make_table(load_records([results]), None, ["bin_0_1.mean3", "params"]))
    header, _, *rows = markdown.splitlines()
    assert "mean3 0–1 px (%)" in header and "params (M)" in header and "| n |" in header
    assert "| **70.0 ± 14.1** |" in rows[0] and "| 50.0 |" in rows[1]  # one decimal, higher is better
    assert rows[0].endswith("| 0.00 |") and rows[1].endswith("| – |")  # 10 parameters in millions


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


def test_bins_figure_is_written_as_pdf_svg_and_300_dpi_png(tmp_path):
    bins = ("bin_0_1", "bin_1_5", "bin_5_20", "bin_gt_20")
    write(tmp_path, "k1", detector="lightpointnet", **{f"{b}.mean3": v for b, v in zip(bins, (0.7, 0.2, 0.05, 0.05))})
    write(tmp_path, "k2", detector="template_line", **{f"{b}.mean3": v for b, v in zip(bins, (0.1, 0.2, 0.3, 0.4))})
    assert main([str(tmp_path)]) == 0
    # rows named by the key that varies, what they share in the title
    assert_figure_files(tmp_path / "report" / "bins_mean3", ["share of mean3 x-errors (%)", "lightpointnet",
                                                            "template_line", "corruption=fog, tracker=none"])
    svg = (tmp_path / "report" / "bins_mean3.svg").read_text()
    assert "fog / lightpointnet" not in svg and "lightpointnet / none" not in svg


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


def test_the_html_page_shows_its_progress_and_a_plain_table_does_not(results, capsys):
    assert main([str(results), "--html", "--out", str(results / "page")]) == 0
    progress = capsys.readouterr().err
    assert "reading records" in progress and "drawing figures" in progress
    assert main([str(results), "--out", str(results / "plain")]) == 0
    assert "reading records" not in capsys.readouterr().err


def test_bins_figure_heads_the_rows_of_each_data_and_names_bars_by_the_rest(tmp_path):
    bins = ("bin_0_1", "bin_1_5", "bin_5_20", "bin_gt_20")
    for key, detector, severity in (("a1", "a", 1), ("b1", "b", 1), ("a5", "a", 5)):
        write(tmp_path, key, detector=detector, severity=severity,
              **{f"{b}.mean3": v for b, v in zip(bins, (0.4, 0.3, 0.2, 0.1))})
    assert main([str(tmp_path)]) == 0
    svg = (tmp_path / "report" / "bins_mean3.svg").read_text()
    assert "corruption.severity=1" in svg and "corruption.severity=5" in svg  # one heading per data
    assert "fog, 1, a" not in svg and "a, none" not in svg  # a bar is named by its detector alone


def test_tab5_keeps_runs_on_other_data_in_rows_of_their_own(tmp_path):
    for key, limit, fps in (("whole", None, 30.0), ("first64", 64, 40.0)):
        write_record(record_path(tmp_path, key), RunRecord(
            key=key, status="ok",
            axes={"detector": "a", "tracker": "none", "corruption": "none", "backend": "pytorch"},
            config={"limit": limit, "backend": {"name": "pytorch", "precision": "fp32"}},
            metrics={"params": 10.0, "throughput_fps.b16": fps}))
    table = tab5(load_records([tmp_path]))
    assert "limit" in table.index.names and sorted(table["fps.throughput"]) == [30.0, 40.0]
    assert table["n"].tolist() == [1, 1]  # never 35 ± 7 over two data
