"""Where generated data lives: $BENCHBENCH_CACHE (default <repo>/cache), one folder per parameter hash."""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

REPO = Path(__file__).resolve().parents[2]
COMPLETE = "meta.json"
"""Written last into a generated folder: its presence means the folder is complete."""


def cache_root(override: str | Path | None = None) -> Path:
    """The cache folder: `override` if given, else $BENCHBENCH_CACHE, else <repo>/cache."""
    if override:
        return Path(override).expanduser()
    return Path(os.environ.get("BENCHBENCH_CACHE", REPO / "cache"))


def params_hash(params: dict[str, Any]) -> str:
    """Short stable hash of JSON-able generation parameters."""
    text = json.dumps(params, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def is_complete(folder: Path) -> bool:
    """True where a generated folder was finished (its meta.json exists)."""
    return (folder / COMPLETE).is_file()


def publish(tmp: Path, final: Path, meta: dict[str, Any]) -> Path:
    """Mark a freshly generated temp folder complete and move it into place (first one wins)."""
    (tmp / COMPLETE).write_text(json.dumps(meta, indent=1, sort_keys=True))
    try:
        tmp.rename(final)
    except OSError:
        # another process finished the same parameters first: keep its folder
        shutil.rmtree(tmp, ignore_errors=True)
    return final


@contextmanager
def generation_lock(final: Path) -> Iterator[None]:
    """Hold <final>.lock while generating, so a second process waits for the first instead of repeating it.

    The OS drops the lock of a process that dies, so a crashed generation never blocks the next.
    """
    final.parent.mkdir(parents=True, exist_ok=True)
    with open(final.parent / f"{final.name}.lock", "w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(f"benchbench: waiting for another process generating {final}", file=sys.stderr)
            fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
