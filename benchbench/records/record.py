"""The record of one run: what the runner writes and every reader reads, as a typed object and as its JSON."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from benchbench.core.ranges import is_number

SCHEMA_VERSION = 1
"""The schema a record says it follows ("schema" in its JSON); this benchbench reads and writes this one."""
STATUSES: tuple[str, ...] = ("ok", "failed", "unavailable")
"""The statuses a written record can have."""
SKIPPED = "skipped"
"""The status of a run that was not run, because another process holds its key; never written."""


@dataclass
class RunRecord:
    """One run: its key, status, axes, resolved config, metrics, timings, environment, fingerprints and files."""

    key: str
    status: str
    axes: dict[str, str]
    config: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, float | None] = field(default_factory=dict)
    artifacts: dict[str, str] = field(default_factory=dict)
    """The run folder, its predictions and (once written) the record itself, relative to the results folder."""
    started: str | None = None
    finished: str | None = None
    timings: dict[str, float] | None = None
    environment: dict[str, Any] | None = None
    fingerprints: dict[str, str] | None = None
    error: str | None = None
    traceback: str | None = None
    warnings: list[str] | None = None
    kept_ok_record: str | None = None
    """Where a run not ok was written beside the ok record of its key, the ok record's path."""
    schema: int = SCHEMA_VERSION
    skip_reason: str | None = field(default=None, metadata={"written": False})
    """Why this run was not run again (its ok record returned as it is, or its key busy); not written."""

    @property
    def skipped(self) -> bool:
        """Whether the run was not run, its record coming from before or its key being busy."""
        return self.skip_reason is not None

    def to_json(self) -> dict[str, Any]:
        """The record as its JSON file holds it: the fields that are set, runtime-only ones left out."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.metadata.get("written", True) and getattr(self, f.name) is not None}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunRecord:
        """The record of a JSON object that `record_problem` passes; keys of no field are left out."""
        names = {f.name for f in dataclasses.fields(cls) if f.metadata.get("written", True)}
        return cls(**{name: value for name, value in data.items() if name in names})


def record_problem(record: Any) -> str | None:
    """None for a JSON object of the shape the runner writes (as far as readers rely on it), else what is wrong."""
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
