"""One process at a time per run key: a lock file per key, held with flock and named with its holder's pid.

The kernel drops an flock when its holder exits, killed or not, so a lock left by a dead process
is free to take without any check of pids; the pid in the file only tells the waiting run who holds it.
"""

from __future__ import annotations

import fcntl
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


class KeyBusy(Exception):
    """Another live process holds the lock of this run key."""

    def __init__(self, path: Path, holder: str) -> None:
        self.path = path
        self.holder = holder
        super().__init__(f"another process (pid {holder}) is running this key (lock {path})")


def lock_path(output_dir: str | Path, key: str) -> Path:
    """The lock file of a run key."""
    return Path(output_dir) / "locks" / f"{key}.lock"


@contextmanager
def key_lock(output_dir: str | Path, key: str) -> Iterator[Path]:
    """Hold the lock of a run key for the block; KeyBusy naming the holder if another process has it."""
    path = lock_path(output_dir, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    # The file stays in place after the block: unlinking it could let a second process lock a fresh
    # inode under the same name while a third still holds the old one.
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise KeyBusy(path, os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        os.close(fd)  # closing the only descriptor releases the flock
