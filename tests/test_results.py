"""Run records: keys, atomic writes, finding ok records."""

import json

import pytest

from benchbench.core.registry import get_plugin_class
from benchbench.records.files import KEY_NEUTRAL, find_ok_record, read_record, record_path, run_key, write_record
from benchbench.records.record import SCHEMA_VERSION, RunRecord
from benchbench.report.reference import reference_dir


class Unserialisable:
    """A value whose conversion to JSON fails."""

    def tolist(self):
        raise RuntimeError("failed half-way")


def test_key_ignores_volatile_keys_but_not_the_rest():
    base = {"seed": 0, "detector": {"name": "a"}, "force": False, "output": {"dir": "x"}}
    same = {**base, "force": True, "output": {"dir": "elsewhere"}}
    assert run_key(base, {"dataset": "d1"}) == run_key(same, {"dataset": "d1"})
    assert run_key(base, {"dataset": "d1"}) != run_key(base, {"dataset": "d2"})
    assert run_key(base, {}) != run_key({**base, "seed": 1}, {})


def test_options_added_later_at_their_neutral_value_keep_the_keys_of_older_records():
    older = read_record(reference_dir() / "dbe35dad8089f226.json")
    assert "weeds_share" not in older.config["dataset"]
    assert run_key(older.config, older.fingerprints) == older.key
    newer = {**older.config, "dataset": {**older.config["dataset"], **{k: v for (g, k), v in KEY_NEUTRAL.items()
                                                                        if g == "dataset"}}}
    assert run_key(newer, older.fingerprints) == older.key
    for option, value in (("weeds_share", 0.3), ("swing_camera", "wheel"), ("swing_track_mm", 137.0)):
        changed = {**newer, "dataset": {**newer["dataset"], option: value}}
        assert run_key(changed, older.fingerprints) != older.key, option


def test_every_key_neutral_option_is_an_option_of_its_group_defaulting_to_that_value():
    config = get_plugin_class("dataset", "synthetic_stills").Config()
    for (group, option), value in KEY_NEUTRAL.items():
        assert group == "dataset" and getattr(config, option) == value, option


AXES = {"detector": "a", "tracker": "none"}


def test_write_is_atomic_and_leaves_no_temp(tmp_path):
    path = record_path(tmp_path, "k1")
    write_record(path, RunRecord(key="k1", status="ok", axes=AXES, metrics={"a": 1.0}))
    assert read_record(path).metrics == {"a": 1.0}
    # a record that fails half-way through serialisation leaves the old file untouched, no temp behind
    with pytest.raises(RuntimeError, match="half-way"):
        write_record(path, RunRecord(key="k1", status="ok", axes=AXES, metrics={"a": 2.0}, timings={"z": Unserialisable()}))
    assert read_record(path).metrics == {"a": 1.0}
    assert [p.name for p in path.parent.iterdir()] == ["k1.json"]


def test_a_record_is_written_with_its_schema_and_only_the_fields_it_has(tmp_path):
    path = write_record(tmp_path / "r.json", RunRecord(key="k", status="failed", axes=AXES, error="boom",
                                                       skip_reason="never written"))
    assert json.loads(path.read_text()) == {"key": "k", "status": "failed", "axes": AXES, "error": "boom",
                                            "schema": SCHEMA_VERSION, "config": {}, "metrics": {}, "artifacts": {}}
    assert read_record(path) == RunRecord(key="k", status="failed", axes=AXES, error="boom")


def test_every_reference_record_reads_back_to_its_own_json():
    files = sorted(reference_dir().glob("*.json"))
    assert files
    for path in files:
        written = json.loads(path.read_text())
        assert written["schema"] == SCHEMA_VERSION
        assert read_record(path).to_json() == written, path.name


def test_status_is_checked(tmp_path):
    with pytest.raises(ValueError, match="status"):
        write_record(tmp_path / "r.json", RunRecord(key="k", status="done", axes=AXES))


def test_find_ok_record_only_finds_ok(tmp_path):
    write_record(record_path(tmp_path, "good"), RunRecord(key="good", status="ok", axes=AXES))
    write_record(record_path(tmp_path, "bad"), RunRecord(key="bad", status="failed", axes=AXES, error="boom"))
    assert find_ok_record(tmp_path, "good").key == "good"
    assert find_ok_record(tmp_path, "bad") is None
    assert find_ok_record(tmp_path, "missing") is None


def test_read_record_names_the_file(tmp_path):
    bad = tmp_path / "not_a_record.json"
    bad.write_text(json.dumps({"hello": 1}))
    with pytest.raises(ValueError, match="not_a_record.json"):
        read_record(bad)
