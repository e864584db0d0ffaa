"""Malformed, foreign and future records: each is left out of a report with one line naming its file and
what is wrong, the good records beside it are still reported, and none is taken as a run's ok record."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchbench.records.files import find_ok_record, record_path, write_record
from benchbench.records.record import RunRecord
from benchbench.records.table import load_records
from benchbench.report.cli import main

GOOD = {"key": "good", "status": "ok", "schema": 1, "axes": {"detector": "a", "tracker": "none"},
        "config": {"seed": 0}, "metrics": {"bin_0_1.mean3": 0.5}}

HOSTILE = {
    "list_metrics": ({**GOOD, "metrics": [1, 2]}, "'metrics' is [1, 2]; expected an object of numbers"),
    "null_metrics": ({**GOOD, "metrics": None}, "'metrics' is None; expected an object of numbers"),
    "text_metric": ({**GOOD, "metrics": {"bin_0_1.mean3": "0.5"}}, "expected an object of numbers"),
    "future_schema": ({**GOOD, "schema": 2}, "schema 2; this benchbench reads schema 1"),
    "unknown_status": ({**GOOD, "status": "great"}, "status 'great'; expected one of ok, failed, unavailable"),
    "no_axes": ({k: v for k, v in GOOD.items() if k != "axes"}, "'axes' is None; expected an object"),
    "list_config": ({**GOOD, "config": []}, "'config' is []; expected an object"),
    "number_key": ({**GOOD, "key": 7}, "expected a JSON object with keys 'key' (a string) and 'status'"),
}


def plant(folder: Path, name: str, text: str) -> Path:
    """A record file written as is."""
    path = folder / "records" / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


@pytest.fixture
def results(tmp_path: Path) -> Path:
    """One good record among every hostile one above and a record nested 100000 deep."""
    write_record(record_path(tmp_path, "good"), RunRecord.from_json(GOOD))
    for name, (record, _) in HOSTILE.items():
        plant(tmp_path, name, json.dumps(record))
    plant(tmp_path, "deep", '{"key": "k", "status": "ok", "metrics": ' + "[" * 100000 + "]" * 100000 + "}")
    return tmp_path


def test_load_records_keeps_the_good_and_names_each_bad_file(results: Path, capsys: pytest.CaptureFixture[str]) -> None:
    frame = load_records([results])
    assert frame["key"].tolist() == ["good"]
    said = capsys.readouterr().err.splitlines()
    for name, (_, wrong) in {**HOSTILE, "deep": (None, "nested too deep")}.items():
        line = next(line for line in said if f"{name}.json" in line)
        assert wrong in line, line


def test_the_report_command_reports_the_good_record(results: Path, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(results), "--no-figures", "--no-reference", "--out", str(tmp_path / "report")]) == 0
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "future_schema.json" in captured.err
    assert (tmp_path / "report" / "table.md").is_file()


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_a_malformed_record_at_a_key_is_no_ok_record(tmp_path: Path, name: str) -> None:
    record, _ = HOSTILE[name]
    plant(tmp_path, "good", json.dumps({**record, "key": "good"} if name != "number_key" else record))
    assert find_ok_record(tmp_path, "good") is None
