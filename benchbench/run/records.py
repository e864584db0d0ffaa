"""Run records: one JSON file per run, keyed by what determines its numbers, written atomically."""

from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any, Iterable
from benchbench.core.paths import atomic_path
from benchbench.core.ranges import is_number

SCHEMA_VERSION = 1
STATUSES: tuple[str, ...] = ("ok", "failed", "unavailable")

VOLATILE_KEYS: tuple[str, ...] = ("force", "output")
"""Top-level config keys that do not change a run's numbers and so stay out of its key."""


def run_key(config: dict[str, Any], fingerprints: dict[str, str]) -> str:
    """Hash of the config (less volatile keys) and the content fingerprints of data and weights."""
    stable = {k: v for k, v in config.items() if k not in VOLATILE_KEYS}
    blob = json.dumps({"config": stable, "fingerprints": fingerprints}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def records_dir(output_dir: str | Path) -> Path:
    """Folder holding the records of an output dir."""
    return Path(output_dir) / "records"


def record_path(output_dir: str | Path, key: str) -> Path:
    """Where the record of a run key lives."""
    return records_dir(output_dir) / f"{key}.json"


FAILED_BESIDE = ".failed.json"
"""Suffix of a failed rerun's record kept beside the ok record of its key, which it does not replace."""


def failed_beside_path(output_dir: str | Path, key: str) -> Path:
    """Where a failed rerun of a key with an ok record is recorded."""
    return records_dir(output_dir) / f"{key}{FAILED_BESIDE}"


def store_record(output_dir: str | Path, record: dict[str, Any]) -> Path:
    """Write a run's record at its key, except that a run not ok never replaces an ok record: it goes beside it."""
    path = record_path(output_dir, record["key"])
    if record.get("status") != "ok" and find_ok_record(output_dir, record["key"]) is not None:
        record["kept_ok_record"] = str(path)
        path = failed_beside_path(output_dir, record["key"])
    return write_record(path, record)


def write_record(path: Path, record: dict[str, Any]) -> Path:
    """Write a record as JSON through a temp file in the same folder and an atomic rename."""
    if record.get("status") not in STATUSES:
        raise ValueError(f"record status must be one of {STATUSES}, got {record.get('status')!r}")
    with atomic_path(path) as tmp, open(tmp, "w") as handle:
        json.dump(record, handle, indent=2, sort_keys=True, default=_json_default)
        handle.flush()
        os.fsync(handle.fileno())
    return path


def _json_default(value: Any) -> Any:
    """JSON for numpy scalars/arrays and paths; NaN stays NaN (json writes it as NaN)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)


def read_record(path: Path) -> dict[str, Any]:
    """Read one record; a clear one-line error names the file if it is not a benchbench record of this schema."""
    try:
        record = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a readable JSON record ({exc})") from exc
    except RecursionError:  # nested deeper than the parser's stack
        raise ValueError(f"{path}: not a readable JSON record (nested too deep)") from None
    problem = record_problem(record)
    if problem:
        raise ValueError(f"{path}: not a benchbench record ({problem})")
    return record


def record_problem(record: Any) -> str | None:
    """None for a record of the shape the runner writes (as far as readers rely on it), else what is wrong."""
    if not isinstance(record, dict) or not isinstance(record.get("key"), str) or "status" not in record:
        return "expected a JSON object with keys 'key' (a string) and 'status'"
    schema = record.get("schema", SCHEMA_VERSION)
    if schema != SCHEMA_VERSION or isinstance(schema, bool):
        return f"schema {schema!r}; this benchbench reads schema {SCHEMA_VERSION}"
    if record["status"] not in STATUSES:
        return f"status {record['status']!r}; expected one of {', '.join(STATUSES)}"
    axes = record.get("axes")
    if not (isinstance(axes, dict) and axes and all(isinstance(name, str) for name in axes.values())):
        return f"'axes' is {short(axes)}; expected an object naming each axis's plugin"
    metrics = record.get("metrics", {})
    if not (isinstance(metrics, dict) and all(value is None or is_number(value) for value in metrics.values())):
        return f"'metrics' is {short(metrics)}; expected an object of numbers"
    for key in ("config", "artifacts"):
        if not isinstance(record.get(key, {}), dict):
            return f"{key!r} is {short(record[key])}; expected an object"
    return None


def short(value: Any) -> str:
    """A value as a message shows it: its repr, cut to 60 characters."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def find_ok_record(output_dir: str | Path, key: str) -> dict[str, Any] | None:
    """The existing record of a key if it finished ok, else None."""
    path = record_path(output_dir, key)
    if not path.exists():
        return None
    try:
        record = read_record(path)
    except ValueError:
        return None
    return record if record.get("status") == "ok" else None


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


def environment() -> dict[str, Any]:
    """Versions, CPU/GPU and git revision of the machine a run ran on."""
    env: dict[str, Any] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu": _cpu_name(),
        "cpu_count": os.cpu_count(),
        "git_revision": _git_revision(),
    }
    for package in ("benchbench", "torch", "numpy", "opencv-python-headless", "onnxruntime", "hydra-core"):
        try:
            env[f"version.{package}"] = metadata.version(package)
        except metadata.PackageNotFoundError:
            env[f"version.{package}"] = None
    try:
        import torch

        env["torch_threads"] = torch.get_num_threads()
        env["gpu"] = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
    except ImportError:
        env["gpu"] = None
    return env


def _cpu_name() -> str:
    """The CPU model name from /proc/cpuinfo, else platform.processor()."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def _git_revision() -> str | None:
    """The git commit of the benchbench source tree, if it is a checkout."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None
