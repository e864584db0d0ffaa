"""Record files: one JSON file per run under <results>/records, named by its key, written atomically, read checked."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterable

from benchbench.core.hashing import key_of
from benchbench.core.paths import atomic_path
from benchbench.records.record import STATUSES, RunRecord, record_problem

VOLATILE_KEYS: tuple[str, ...] = ("force", "output")
"""Top-level config keys that do not change a run's numbers and so stay out of its key."""
KEY_NEUTRAL: dict[tuple[str, str], Any] = {
    ("dataset", "swing_camera"): "rail",
    ("dataset", "swing_track_mm"): 0.0,
    ("dataset", "weeds_share"): 0.0,
}
"""Options added after records were keyed, each at the value that does what runs made before it did.

Left out of a run's key at that value, so that an option added later does not change the key of
every run made without it, and reruns find the records made before it existed.
"""
FAILED_BESIDE = ".failed.json"
"""Suffix of a failed rerun's record kept beside the ok record of its key, which it does not replace."""


def run_key(config: dict[str, Any], fingerprints: dict[str, str]) -> str:
    """Hash of the config (less volatile keys and key-neutral options) and the content fingerprints of data and weights."""
    stable = {k: _less_neutral(k, v) for k, v in config.items() if k not in VOLATILE_KEYS}
    return key_of({"config": stable, "fingerprints": fingerprints})


def _less_neutral(group: str, options: Any) -> Any:
    """A config group's options less those at their KEY_NEUTRAL value."""
    if not isinstance(options, dict):
        return options
    return {k: v for k, v in options.items() if KEY_NEUTRAL.get((group, k), _NOT_NEUTRAL) != v}


_NOT_NEUTRAL = object()


def records_dir(output_dir: str | Path) -> Path:
    """Folder holding the records of an output dir."""
    return Path(output_dir) / "records"


def record_path(output_dir: str | Path, key: str) -> Path:
    """Where the record of a run key lives."""
    return records_dir(output_dir) / f"{key}.json"


def failed_beside_path(output_dir: str | Path, key: str) -> Path:
    """Where a failed rerun of a key with an ok record is recorded."""
    return records_dir(output_dir) / f"{key}{FAILED_BESIDE}"


def store_record(output_dir: str | Path, record: RunRecord) -> Path:
    """Write a run's record at its key, except that a run not ok never replaces an ok record: it goes beside it."""
    path = record_path(output_dir, record.key)
    if record.status != "ok" and find_ok_record(output_dir, record.key) is not None:
        record.kept_ok_record = str(path)
        path = failed_beside_path(output_dir, record.key)
    return write_record(path, record)


def write_record(path: Path, record: RunRecord) -> Path:
    """Write a record as JSON through a temp file in the same folder and an atomic rename."""
    if record.status not in STATUSES:
        raise ValueError(f"record status must be one of {STATUSES}, got {record.status!r}")
    with atomic_path(path) as tmp, open(tmp, "w") as handle:
        json.dump(record.to_json(), handle, indent=2, sort_keys=True, default=_json_default)
        handle.flush()
        os.fsync(handle.fileno())
    return path


def _json_default(value: Any) -> Any:
    """JSON for numpy scalars/arrays and paths; NaN stays NaN (json writes it as NaN)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)


def read_record(path: Path) -> RunRecord:
    """Read one record; a clear one-line error names the file if it is not a benchbench record of this schema."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a readable JSON record ({exc})") from exc
    except RecursionError:  # nested deeper than the parser's stack
        raise ValueError(f"{path}: not a readable JSON record (nested too deep)") from None
    problem = record_problem(data)
    if problem:
        raise ValueError(f"{path}: not a benchbench record ({problem})")
    return RunRecord.from_json(data)


def find_ok_record(output_dir: str | Path, key: str) -> RunRecord | None:
    """The existing record of a key if it finished ok, else None."""
    path = record_path(output_dir, key)
    if not path.exists():
        return None
    try:
        record = read_record(path)
    except ValueError:
        return None
    return record if record.status == "ok" else None


def iter_record_files(paths: Iterable[str | Path]) -> list[Path]:
    """Every *.json record under the given files or folders (recursively), sorted.

    In folders, failed reruns kept beside an ok record (*.failed.json) are left out: the ok record stands.
    """
    found: list[Path] = []
    for entry in map(Path, paths):
        if entry.is_dir():
            found.extend(p for p in entry.rglob("*.json") if not p.name.startswith(".") and not p.name.endswith(FAILED_BESIDE))
        elif entry.is_file():
            found.append(entry)
        else:
            raise FileNotFoundError(f"{entry}: no such file or folder of records")
    return sorted(set(found))

