"""Where benchbench keeps generated files, and writing files so that no reader sees half of one."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


def cache_dir(override: str | Path | None = None) -> Path:
    """The cache folder: `override` if given, else $BENCHBENCH_CACHE, else $XDG_CACHE_HOME/benchbench (~/.cache)."""
    if override:
        return Path(override).expanduser()
    if os.environ.get("BENCHBENCH_CACHE"):
        return Path(os.environ["BENCHBENCH_CACHE"]).expanduser()
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache").expanduser() / "benchbench"


def current_umask() -> int:
    """The process's file-creation mask."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temp path beside `path` to write to; renamed onto `path` when the block ends without error.

    The rename is atomic on one file system, so a reader sees the old file or the whole new one,
    and a process killed while writing leaves at most a hidden temp file, never a half file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp" + path.suffix)
    os.close(fd)
    tmp = Path(name)
    # mkstemp makes the file private (0600); the finished file gets the permissions of any new file
    os.chmod(tmp, 0o666 & ~current_umask())
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
