"""How long and how hard a detector trains: the profiles `profile=NAME` picks."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class TrainProfile:
    """How long and how hard to train; `quick` for tests, `full` sized for a 2-core CPU."""

    epochs: int = 10
    milestones: list[float] = field(default_factory=lambda: [0.5, 0.8])
    """Learning-rate drops as fractions of the epochs (the paper's code: 30/60/90 of 100 epochs;
    a short CPU run keeps the high rate longer, since its last 40% at ≤ 1e-5 would be wasted)."""
    gamma: float = 0.1
    """Factor of each learning-rate drop."""
    lr: float = 1e-3
    """Adam's learning rate before the first drop."""
    batch_size: int = 16
    max_steps: int = 0
    """Stop after this many optimiser steps in all (0: no limit)."""
    train_limit: int = 0
    """Use only the first N training samples (0: all)."""
    val_limit: int = 0
    """Use only the first N validation samples (0: all)."""
    stage2_epochs: int = 10
    """Two-stage objectives (BlazePose): epochs of the second stage after the first stage's `epochs`."""
    max_minutes: float = 0.0
    """A wall-clock budget of optimisation (0: none). Training stops when it is spent; the
    milestones then fall at fractions of the budget instead of the epochs, and a multi-stage
    objective gives each stage the budget's share of its epochs."""


PROFILES: dict[str, TrainProfile] = {
    "quick": TrainProfile(epochs=3, milestones=[0.67], batch_size=8, max_steps=300, train_limit=64, val_limit=24,
                          stage2_epochs=2),
    "full": TrainProfile(),
    "paper": TrainProfile(epochs=100, milestones=[0.3, 0.6, 0.9], stage2_epochs=100),
    "budget": TrainProfile(epochs=1000, stage2_epochs=1000, max_minutes=8.0),
}
"""quick: a few hundred steps on a few images (tests); full: CPU-sized; paper: the paper's 100 epochs;
budget: the same CPU time for every network (the comparison of README's learned-detector table)."""
