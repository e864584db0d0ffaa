"""The files every training run keeps in its folder: last.pt to resume from and the best epochs.

Every trainer writes them through the training loop, in the one checkpoint format of
benchbench.nn.checkpoints: weights with their CheckpointMeta, and in last.pt the optimiser,
scheduler and training state besides.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from torch import nn

from benchbench.nn.checkpoints import CheckpointMeta, checkpoint_meta, read_checkpoint, save_checkpoint

RESUME_FILE = "last.pt"


def read_resume(out: Path, program: str) -> dict[str, Any] | None:
    """The payload of <out>/last.pt, None without one; SystemExit naming the file where it is refused."""
    path = out / RESUME_FILE
    if not path.is_file():
        return None
    try:
        return read_checkpoint(path)
    except ValueError as exc:  # CheckpointRefused, CheckpointMismatch: never unpickled, never overwritten
        raise SystemExit(f"{program}: {exc}; pass resume=false or another output folder") from None


def check_same_run(payload: dict[str, Any], out: Path, program: str, plugin: str, data_fingerprint: str) -> None:
    """SystemExit naming the resume file where it was written for another plugin or other data."""
    meta = checkpoint_meta(payload)
    if meta.plugin != plugin or meta.data_fingerprint != data_fingerprint:
        raise SystemExit(f"{program}: {out / RESUME_FILE} is for {meta.axis} {meta.plugin!r} on other data; "
                         f"pass resume=false or another output folder")


def check_same_options(payload: dict[str, Any], out: Path, program: str, options: dict[str, Any]) -> None:
    """SystemExit naming the resume file where it was trained with other options than `options` (a schedule or
    network that cannot continue another's)."""
    if payload["meta"]["train"].get("options") != options:
        raise SystemExit(f"{program}: {out / RESUME_FILE} was trained with other options; "
                         f"pass resume=false or another run_dir=")


def save_epoch(out: Path, network: nn.Module, meta: CheckpointMeta, best: list[str], **resume: Any) -> None:
    """Write the epoch's weights to each file named in `best` (it is the best so far there), then last.pt with `resume`."""
    for name in best:
        save_checkpoint(out / name, network, meta)
    save_checkpoint(out / RESUME_FILE, network, meta, **resume)
