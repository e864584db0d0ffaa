"""The options every training command has, whatever it trains."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class RunOptions:
    """Splits, seed, threads, resuming and how often last.pt is written."""

    train_split: str = "train"
    val_split: str = "val"
    seed: int = 0
    """Seeds the network's initialisation, the order of every epoch and every random draw of a step."""
    threads: int = 0
    """torch threads (0: torch's default)."""
    resume: bool = True
    """Continue from last.pt in the run's folder where it exists (made with the same options and data)."""
    checkpoint_s: float = 60.0
    """Seconds between the writes of last.pt within an epoch (also written after a run's first step, at
    each epoch's end and on Ctrl-C), so that a stopped run resumes where it was."""
