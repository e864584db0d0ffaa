"""Generated records and plugin answers thrown at their readers and checks: a record file reads into the shape
the report relies on or is refused with one line naming it; a plugin's answer passes the contract checks only
as values the metrics can score, else a one-line ContractViolation naming the plugin; nothing else is raised."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import event
from hypothesis import strategies as st

from benchbench.core.contracts import VERDICTS, TrackStep
from benchbench.records.files import find_ok_record, read_record
from benchbench.records.record import SCHEMA_VERSION, STATUSES, RunRecord
from benchbench.records.table import load_records
from benchbench.run.contracts_check import ContractViolation, check_corrupted, check_step, checked_points
from support.fuzzing import depths, fuzz

json_scalar = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=8))
json_value = st.recursive(json_scalar, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)), max_leaves=10)
VALID = {"key": "k", "status": "ok", "schema": 1, "axes": {"detector": "a", "tracker": "none"},
         "config": {"seed": 0}, "metrics": {"bin_0_1.mean3": 0.5, "n_frames": 6.0}, "artifacts": {}}


@st.composite
def record_file(draw: st.DrawFn) -> bytes:
    """A record file: mostly the runner's shape with fields replaced, dropped or added, else random bytes or JSON."""
    kind = draw(st.sampled_from(["record"] * 8 + ["bytes", "value", "deep"]))
    if kind == "bytes":
        return draw(st.binary(max_size=64))
    if kind == "value":
        return json.dumps(draw(json_value)).encode()
    if kind == "deep":
        depth = 10 ** draw(st.integers(1, 5))
        return ('{"key": "k", "status": "ok", "metrics": ' + "[" * depth + "]" * depth + "}").encode()
    record: dict[str, Any] = dict(VALID)
    for key in draw(st.lists(st.sampled_from(sorted(VALID)), max_size=3)):
        if draw(st.booleans()):
            record.pop(key, None)
        else:
            record[key] = draw(st.one_of(json_value, st.sampled_from([*STATUSES, "great", 2, 0, "1"])))
    if draw(st.booleans()):
        record["metrics"] = draw(st.dictionaries(st.text(max_size=6), json_scalar, max_size=4))
    text = json.dumps(record)
    return text[: draw(st.integers(0, len(text)))].encode() if draw(st.integers(0, 9)) == 0 else text.encode()


def assert_record_shape(record: RunRecord) -> None:
    """What the report and the runner rely on in a record that was read."""
    assert isinstance(record.key, str) and record.status in STATUSES and record.schema == SCHEMA_VERSION
    assert isinstance(record.axes, dict) and record.axes and all(isinstance(v, str) for v in record.axes.values())
    assert isinstance(record.metrics, dict)
    assert all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in record.metrics.values())
    assert isinstance(record.config, dict) and isinstance(record.artifacts, dict)


def check_record_files(files: list[bytes]) -> None:
    """Each record file reads into the runner's shape or is a one-line ValueError naming it; a report of all of
    them keeps exactly the readable ones; none is an ok record at its key unless it reads as one."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "records"
        folder.mkdir()
        readable = []
        for k, content in enumerate(files):
            path = folder / f"r{k}.json"
            path.write_bytes(content)
            try:
                record = read_record(path)
            except ValueError as error:
                event("record: refused")
                assert str(error).startswith(f"{path}: ") and "\n" not in str(error)
                assert find_ok_record(Path(tmp), f"r{k}") is None
            else:
                event("record: read")
                assert_record_shape(record)
                readable.append(str(path))
        frame = load_records([folder])
        assert sorted(frame["record"] if len(frame) else []) == sorted(readable)


@depths(150, 3000)
def test_record_files_read_into_the_runners_shape_or_are_named(examples: int) -> None:
    fuzz(examples, check_record_files, files=st.lists(record_file(), min_size=1, max_size=3))


weird_number = st.sampled_from([np.nan, np.inf, -np.inf, 1e6, -1e6, 1e300, 0.0, -0.0, 255.0, 256.0])

def cast(values: list[float], dtype: Any) -> np.ndarray:
    """Values as an array of `dtype`, those beyond its range infinite (as a plugin's cast makes them)."""
    with np.errstate(over="ignore"):
        return np.asarray(values, dtype=dtype)


@st.composite
def answer(draw: st.DrawFn) -> Any:
    """A detector's answer for two images: a float array of points with odd values, or anything else."""
    kind = draw(st.sampled_from(["points"] * 6 + ["array", "value"]))
    if kind == "value":
        return draw(st.one_of(json_value, st.tuples(json_scalar, json_scalar)))
    if kind == "array":
        dtype = draw(st.sampled_from([np.float64, np.int64, np.uint8, np.bool_, np.complex64]))
        shape = draw(st.sampled_from([(2, 3, 2), (1, 3, 2), (3, 2), (2, 2, 3), (0, 3, 2), (2, 3, 2, 1)]))
        return np.zeros(shape, dtype)
    values = draw(st.lists(st.one_of(st.floats(-10, 300), weird_number), min_size=12, max_size=12))
    return cast(values, draw(st.sampled_from([np.float32, np.float64, np.float16]))).reshape(2, 3, 2)


def assert_one_line_violation(error: ContractViolation, who: str) -> None:
    """The checks' own error: one line naming the plugin."""
    assert str(error).startswith(who) and "\n" not in str(error)


def check_answers(points: Any, corrupted: Any, step: Any) -> None:
    """Each answer passes as values the metrics can score, or is a one-line ContractViolation naming its plugin."""
    try:
        checked = checked_points(points, 2, "detector 'fuzzed'")
    except ContractViolation as error:
        event("detector: violation")
        assert_one_line_violation(error, "detector 'fuzzed'")
    else:
        event("detector: passed")
        assert checked.dtype == np.float32 and checked.shape == (2, 3, 2) and not np.isinf(checked).any()
    image = np.zeros((32, 48, 3), np.uint8)
    keypoints = np.array([[10.0, 20.0], [20.0, 20.0], [np.nan, np.nan]], np.float32)
    try:
        check_corrupted(image, keypoints, corrupted, "corruption 'fuzzed'")
    except ContractViolation as error:
        event("corruption: violation")
        assert_one_line_violation(error, "corruption 'fuzzed'")
    else:
        event("corruption: passed")
        out_image, out_keypoints = corrupted
        assert out_image.shape == image.shape and out_image.dtype == image.dtype
        known = np.asarray(out_keypoints, np.float64)[:2]
        assert np.isfinite(known).all() and (np.abs(known) <= 2 * 48).all()
    try:
        checked_step = check_step(step, "tracker 'fuzzed'")
    except ContractViolation as error:
        event("tracker: violation")
        assert_one_line_violation(error, "tracker 'fuzzed'")
    else:
        event("tracker: passed")
        assert checked_step.verdict in VERDICTS and np.asarray(checked_step.points).shape == (3, 2)
        assert all(isinstance(rule, str) for rule in checked_step.fired_rules)
        assert ";".join(checked_step.fired_rules).count(";") == max(len(checked_step.fired_rules) - 1, 0)


@st.composite
def corruption_result(draw: st.DrawFn) -> Any:
    """A corruption's answer for a 32×48 image and three keypoints: mostly (image, keypoints) with odd values."""
    if draw(st.integers(0, 9)) == 0:
        return draw(json_value)
    image = draw(st.sampled_from([np.zeros((32, 48, 3), np.uint8), np.zeros((32, 48, 3), np.float32),
                                  np.zeros((48, 32, 3), np.uint8), "image"]))
    values = draw(st.lists(st.one_of(st.floats(-100, 100), weird_number), min_size=6, max_size=6))
    keypoints = draw(st.sampled_from([
        cast(values, np.float32).reshape(3, 2), cast(values, np.float64).reshape(3, 2),
        cast(values[:4], np.float32).reshape(2, 2), cast(values, object).reshape(3, 2), None,
    ]))
    return (image, keypoints) if draw(st.integers(0, 9)) else (image, keypoints, None)


@st.composite
def track_step(draw: st.DrawFn) -> Any:
    """A tracker's answer: a TrackStep with odd points, verdicts and fired rules, or anything else."""
    if draw(st.integers(0, 9)) == 0:
        return draw(json_value)
    points = draw(st.sampled_from([np.zeros((3, 2), np.float32), np.zeros((3, 2), np.int64), np.zeros((2, 2)),
                                   [[0.0, 1.0], [2.0]], "points", None]))
    verdict = draw(st.one_of(st.sampled_from([*VERDICTS, "banana", ""]), json_scalar, st.just(np.array(["accepted"]))))
    rules = draw(st.one_of(st.lists(st.text(max_size=4), max_size=3).map(tuple), st.text(max_size=6), json_value))
    return TrackStep(points=points, verdict=verdict, fired_rules=rules)


@depths(150, 3000)
def test_plugin_answers_pass_as_scorable_values_or_are_named_violations(examples: int) -> None:
    fuzz(examples, check_answers, points=answer(), corrupted=corruption_result(), step=track_step())
