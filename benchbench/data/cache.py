"""Generated data in the cache (benchbench.core.paths.cache_dir): one folder per parameter hash, published when complete."""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

from benchbench.core.hashing import file_fingerprint

META = "meta.json"
"""The generation parameters and counts of a generated folder of stills or swing sets."""
MANIFEST = "manifest.json"
"""Written last into a generated folder: every file's size, modification time and SHA-256. A
folder is complete when it has one, and trusted while every file it lists is unchanged."""


def without_defaults(key: dict[str, Any], **defaults: Any) -> dict[str, Any]:
    """A cache key less the entries that equal the given defaults.

    A generation parameter added later, left at its default, so keeps the folders of the sets made
    before it existed.
    """
    return {k: v for k, v in key.items() if k not in defaults or v != defaults[k]}


def held_files(folder: Path) -> list[Path]:
    """Every file under `folder` but its manifest, sorted."""
    return sorted(p for p in folder.rglob("*") if p.is_file() and p.name != MANIFEST)


def write_manifest(folder: Path) -> None:
    """List every file under `folder` with its size, modification time and SHA-256 in its manifest."""
    entries = {}
    for path in held_files(folder):
        stat = path.stat()
        entries[path.relative_to(folder).as_posix()] = [stat.st_size, stat.st_mtime_ns, file_fingerprint(path)]
    (folder / MANIFEST).write_text(json.dumps(entries, indent=0, sort_keys=True))


def manifest_problem(folder: Path) -> str | None:
    """None where every file of the folder's manifest is there unchanged; else what is wrong, naming the file."""
    manifest = folder / MANIFEST
    if not manifest.is_file():
        return f"{folder} is incomplete (no {MANIFEST})"
    try:
        entries = json.loads(manifest.read_text())
        listed = [(folder / name, int(size), int(mtime), str(digest)) for name, (size, mtime, digest) in entries.items()]
    except (ValueError, TypeError, AttributeError, UnicodeDecodeError) as exc:
        return f"{manifest} is not a manifest ({exc})"
    for path, size, mtime, digest in listed:
        try:
            stat = path.stat()
        except OSError:
            return f"{path} is missing"
        if stat.st_size != size:
            return f"{path} has {stat.st_size} bytes where its manifest says {size}"
        # a file of unchanged size and time is not hashed again, so checking costs milliseconds
        if stat.st_mtime_ns != mtime and file_fingerprint(path) != digest:
            return f"{path} differs from its manifest"
    # readers take a folder's files by listing it: a file added after generation would be read as generated
    unlisted = [name for name in (p.relative_to(folder).as_posix() for p in held_files(folder)) if name not in entries]
    if unlisted:
        return f"{folder} holds files its {MANIFEST} does not list: {', '.join(unlisted[:5])}"
    return None


def cached_folder(final: Path, fill: Callable[[Path], dict[str, Any] | None]) -> Path:
    """`final` where it is complete and intact; otherwise generated afresh by `fill(temp folder)`.

    `fill` writes the files and returns the folder's meta.json content (None: it wrote its own).
    Under the generation lock, temp folders left by a killed generation are removed, and a folder
    that fails its manifest (a file edited, truncated or missing) is said so and generated again.
    """
    if manifest_problem(final) is None:
        return final
    with generation_lock(final):
        problem = manifest_problem(final)
        if problem is None:
            return final  # another process generated it while this one waited
        for stale in final.parent.glob(f"{final.name}.tmp-*"):
            shutil.rmtree(stale, ignore_errors=True)
        if final.exists():
            print(f"benchbench: generating {final} again: {problem}", file=sys.stderr)
            shutil.rmtree(final)
        tmp = final.parent / f"{final.name}.tmp-{os.getpid()}"
        tmp.mkdir(parents=True)
        meta = fill(tmp)
        if meta is not None:
            (tmp / META).write_text(json.dumps(meta, indent=1, sort_keys=True))
        write_manifest(tmp)
        tmp.rename(final)
    return final


@contextmanager
def generation_lock(final: Path) -> Iterator[None]:
    """Hold <final>.lock while generating, so a second process waits for the first instead of repeating it.

    The OS drops the lock of a process that dies, so a crashed generation never blocks the next.
    The lock file holds the generating process's id: a worker whose own parent holds the lock
    (a script without a main guard, run again in each spawned worker) would wait for ever, so it fails.
    """
    final.parent.mkdir(parents=True, exist_ok=True)
    # append mode: opening must not erase the id of a holder before the lock is ours
    with open(final.parent / f"{final.name}.lock", "a+") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip()
            if holder == str(os.getppid()):
                raise RuntimeError(
                    f"{final} is being generated by this process's parent (pid {holder}), which waits for "
                    "this worker: the script that started it runs again in each worker; guard its top level "
                    "with `if __name__ == \"__main__\":`") from None
            print(f"benchbench: waiting for process {holder or '(unknown)'} generating {final}", file=sys.stderr)
            fcntl.flock(handle, fcntl.LOCK_EX)
        handle.truncate(0)
        handle.write(str(os.getpid()))
        handle.flush()
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
