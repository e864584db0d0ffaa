"""Learning-rate schedules the training loop follows: drops at milestones, or torch's one-cycle."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import torch


@dataclass(frozen=True)
class StepDecay:
    """The learning rate × gamma at each milestone passed; milestones are fractions of the epochs or of the time."""

    lr: float
    gamma: float
    milestones: tuple[float, ...]

    def milestone_epochs(self, epochs: int) -> list[int]:
        """Epoch indices of the drops for a stage of `epochs` epochs."""
        return sorted({max(1, round(f * epochs)) for f in self.milestones if round(f * epochs) < epochs})

    def at_epoch(self, epoch: int, epochs: int) -> float:
        """The rate of epoch `epoch` (0-based) of a stage of `epochs` epochs."""
        return self.lr * self.gamma ** sum(epoch >= m for m in self.milestone_epochs(epochs))

    def at_fraction(self, fraction: float) -> float:
        """The rate after `fraction` of a time budget."""
        return self.lr * self.gamma ** sum(fraction >= f for f in self.milestones)


class Schedule(Protocol):
    """What the loop asks of a schedule around each optimiser step."""

    def before_step(self, optimizer: torch.optim.Optimizer, epoch: int, epochs: int, spent_fraction: float) -> None:
        """Set the rate of the coming step (epoch of the stage, its epochs, the share of its budget spent)."""

    def after_step(self) -> None:
        """Advance after an optimiser step."""

    def state_dict(self) -> dict[str, Any] | None:
        """What last.pt keeps to continue the schedule (None: it follows from the training state)."""


class DecaySchedule:
    """StepDecay by epochs, or by the spent share of a time budget where the stage has one.

    The rate is set before every step from (schedule, progress), so a resumed run follows the schedule
    it is given now.
    """

    def __init__(self, decay: StepDecay, budgeted: bool) -> None:
        self.decay, self.budgeted = decay, budgeted

    def before_step(self, optimizer: torch.optim.Optimizer, epoch: int, epochs: int, spent_fraction: float) -> None:
        """Set every parameter group's rate."""
        rate = self.decay.at_fraction(spent_fraction) if self.budgeted else self.decay.at_epoch(epoch, epochs)
        for group in optimizer.param_groups:
            group["lr"] = rate

    def after_step(self) -> None:
        """Nothing: the rate follows from the progress."""

    def state_dict(self) -> None:
        """None: the rate follows from the training state."""
        return None


class OneCycle:
    """torch's one-cycle schedule (rate and momentum) over a fixed number of steps, stepped after each one."""

    def __init__(self, optimizer: torch.optim.Optimizer, lr: float, total_steps: int, pct_start: float,
                 state: dict[str, Any] | None = None) -> None:
        self.scheduler = torch.optim.lr_scheduler.OneCycleLR(optimizer, max_lr=lr, total_steps=total_steps,
                                                             pct_start=pct_start)
        if state is not None:
            self.scheduler.load_state_dict(state)

    def before_step(self, optimizer: torch.optim.Optimizer, epoch: int, epochs: int, spent_fraction: float) -> None:
        """Nothing: the scheduler set the rate after the previous step."""

    def after_step(self) -> None:
        """Advance the cycle."""
        self.scheduler.step()

    def state_dict(self) -> dict[str, Any]:
        """The scheduler's state."""
        return self.scheduler.state_dict()
