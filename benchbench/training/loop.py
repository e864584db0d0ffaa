"""The one training loop: stages of epochs or of a time budget, a learning-rate schedule, validation after
every epoch, the best checkpoint by a validation figure, last.pt to resume from (within an epoch too, and
on Ctrl-C), and a progress bar. A trainer supplies its data, its loss on a batch and its validation."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from benchbench.nn.checkpoints import CheckpointMeta, read_checkpoint
from benchbench.training.epochs import RESUME_FILE, check_same_options, check_same_run, save_epoch
from benchbench.training.schedule import Schedule

Metrics = dict[str, float]


@dataclass(frozen=True)
class Selection:
    """The validation figure the best checkpoint is chosen on."""

    metric: str
    higher_is_better: bool = False

    def better(self, metrics: Metrics, best: Metrics | None) -> bool:
        """Whether `metrics` beat the best so far (None: there is none yet)."""
        if best is None:
            return True
        new, old = metrics[self.metric], best[self.metric]
        return new > old if self.higher_is_better else new < old


MEAN_X_ERROR = Selection("err_px_mean.mean3")
"""The point trainers' choice: the lowest mean x-error of the three points on the validation split."""


@dataclass
class Stage:
    """One stage of a run: how long, what it trains, its loss on a batch, its validation, its best files."""

    name: str
    epochs: int
    loss: Callable[[Any], torch.Tensor]
    validate: Callable[[], Metrics]
    trainable: Callable[[], list[nn.Parameter]]
    """Put the network in training mode with what the stage does not train frozen; the parameters it trains."""
    best_files: tuple[str, ...] = ("best.pt",)
    budget_s: float = 0.0
    """Seconds of optimisation the stage may spend (0: no budget)."""


@dataclass
class Run:
    """Everything the loop needs of a trainer besides its stages."""

    program: str
    """The command's name in messages."""
    label: str
    """What the progress bar and the epoch lines name (a plugin)."""
    out: Path
    network: nn.Module
    plugin: str
    data_fingerprint: str
    samples: int
    """Training samples an epoch goes through once."""
    batch_size: int
    batches: Callable[[int, list[np.ndarray], int], Iterable[Any]]
    """(epoch, the epoch's index batches left, the number of the first of them) -> the batches the loss takes."""
    optimizer: Callable[[list[nn.Parameter]], torch.optim.Optimizer]
    schedule: Callable[[torch.optim.Optimizer, Stage, dict[str, Any] | None], Schedule]
    """(optimizer, stage, the schedule's state from last.pt or None) -> the stage's schedule."""
    meta: Callable[[int, Metrics], CheckpointMeta]
    """(epochs trained, validation figures) -> the checkpoint's metadata."""
    selection: Selection
    summary: Callable[[Metrics], str]
    """The validation figures of an epoch's line."""
    seed: int
    options: dict[str, Any] | None = None
    """Options a resumed run must share with the one it continues (None: not checked)."""
    max_steps: int = 0
    """Stop after this many optimiser steps in all (0: no limit)."""
    patience: int = 0
    """Stop when the selection figure has not improved for this many epochs (0: never)."""
    checkpoint_s: float = 60.0
    on_best: Callable[[], None] | None = None
    """Called after a new best checkpoint is written."""


def index_batches(n: int, batch_size: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Shuffled index batches covering n samples once (the last one may be smaller)."""
    order = rng.permutation(n)
    return [order[start : start + batch_size] for start in range(0, n, batch_size)]


def fresh_state() -> dict[str, Any]:
    """The training state of a run that has not trained yet."""
    return {"epoch": 0, "step": 0, "epoch_step": 0, "spent": {}, "best": {}, "best_epoch": {}, "history": []}


def stage_keyed(state: dict[str, Any], stage: str, selection: Selection) -> dict[str, Any]:
    """A resumed training state with its spent time, best figures and best epoch keyed by stage.

    One-stage runs of the RoI and refiner trainers keep them unkeyed in last.pt files of the first format.
    """
    state = {**fresh_state(), **state}
    if not isinstance(state["spent"], dict):
        state["spent"] = {stage: state["spent"]}
    best = state["best"]
    if best is None:
        state["best"] = {}
    elif not isinstance(best, dict):
        state["best"] = {stage: {selection.metric: best}}
    elif best and not isinstance(next(iter(best.values())), dict):
        state["best"] = {stage: best}
    if not isinstance(state["best_epoch"], dict):
        state["best_epoch"] = {stage: state["best_epoch"]}
    return state


def train_loop(run: Run, stages: list[Stage], payload: dict[str, Any] | None) -> dict[str, Any]:
    """Train the stages one after another, resuming from `payload` (a last.pt) where given; the final state."""
    state = fresh_state()
    if payload is not None:
        check_same_run(payload, run.out, run.program, run.plugin, run.data_fingerprint)
        if run.options is not None:
            check_same_options(payload, run.out, run.program, run.options)
        run.network.load_state_dict(payload["state_dict"])
        state = stage_keyed(payload["train_state"], stages[0].name, run.selection)
        within = f", step {state['epoch_step']} of epoch {state['epoch'] + 1}" if state["epoch_step"] else ""
        print(f"resuming from {run.out / RESUME_FILE} after epoch {state['epoch']}{within}", file=sys.stderr)
    first = 0
    for index, stage in enumerate(stages):
        end = first + stage.epochs
        if state["epoch"] < end:
            if index > 0 and state["epoch"] == first:
                # The next stage starts from the previous stage's best weights, not its last ones.
                best_file = run.out / stages[index - 1].best_files[0]
                if best_file.is_file():
                    run.network.load_state_dict(read_checkpoint(best_file)["state_dict"])
            optimizer = run.optimizer(stage.trainable())
            resumed = payload if payload is not None and payload.get("stage", stage.name) == stage.name else None
            if resumed is not None:
                optimizer.load_state_dict(resumed["optimizer"])
            schedule = run.schedule(optimizer, stage, resumed.get("scheduler") if resumed else None)
            train_stage(run, stage, first, index == len(stages) - 1, optimizer, schedule, state)
        first = end
        payload = None
    return state


def train_stage(run: Run, stage: Stage, first: int, last_stage: bool, optimizer: torch.optim.Optimizer,
                schedule: Schedule, state: dict[str, Any]) -> None:
    """Train one stage until its epochs, its budget or the run's steps are spent (stage epochs from `first`)."""
    end = first + stage.epochs
    spent = state["spent"]

    def budget_spent() -> bool:
        return bool(stage.budget_s) and spent.get(stage.name, 0.0) >= stage.budget_s

    def finished() -> bool:
        return state["epoch"] >= end or bool(run.max_steps) and state["step"] >= run.max_steps or budget_spent()

    def save_resume() -> None:
        # mid-epoch: the weights after the epoch's last finished step, resumed from the next batch
        last = state["history"][-1].get("val", {}) if state["history"] else {}
        save_epoch(run.out, run.network, run.meta(state["epoch"], last), [], **resume_payload(stage, optimizer, schedule, state))

    saved_at = -float("inf")  # the first step of a run is saved at once: a run stopped early still resumes
    try:
        while not finished():
            epoch = state["epoch"]
            started = time.perf_counter()
            stage.trainable()
            order = index_batches(run.samples, run.batch_size, np.random.default_rng([run.seed, epoch]))
            done = state["epoch_step"]  # batches of this epoch trained before a stop
            losses: list[float] = []
            budget = f", {spent.get(stage.name, 0.0) / 60:.1f}/{stage.budget_s / 60:.1f} min" if stage.budget_s else ""
            bar = tqdm(run.batches(epoch, order[done:], done), total=len(order), initial=done,
                       desc=f"{run.label} {stage.name} epoch {epoch - first + 1}{budget or f'/{stage.epochs}'}",
                       unit="step", mininterval=1.0 if sys.stderr.isatty() else 30.0)
            last_best = state["history"][-1].get("val", {}).get(run.selection.metric) if state["history"] else None
            for batch in bar:
                step_started = time.perf_counter()
                schedule.before_step(optimizer, epoch - first, stage.epochs,
                                     spent.get(stage.name, 0.0) / stage.budget_s if stage.budget_s else 0.0)
                loss = stage.loss(batch)
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                schedule.after_step()
                losses.append(float(loss.detach()))
                state["step"] += 1
                state["epoch_step"] += 1
                bar.set_postfix(loss=f"{np.mean(losses[-50:]):.4g}", val=f"{last_best:.4g}" if last_best is not None else "-")
                spent[stage.name] = spent.get(stage.name, 0.0) + time.perf_counter() - step_started
                if time.monotonic() - saved_at >= run.checkpoint_s:
                    save_resume()
                    saved_at = time.monotonic()
                if finished():
                    break
            bar.close()
            metrics = stage.validate()
            # A spent budget ends a stage that another follows, whatever its epoch count; the last stage keeps
            # its count, so that a run resumed with a larger budget trains on.
            state["epoch"] = end if budget_spent() and not last_stage else epoch + 1
            state["epoch_step"] = 0
            entry = {"epoch": epoch + 1, "stage": stage.name, "loss": float(np.mean(losses)) if losses else float("nan"),
                     "seconds": time.perf_counter() - started, "spent_s": spent.get(stage.name, 0.0),
                     "lr": optimizer.param_groups[0]["lr"], "val": metrics}
            state["history"].append(entry)
            improved = run.selection.better(metrics, state["best"].get(stage.name))
            if improved:
                state["best"][stage.name] = metrics
                state["best_epoch"][stage.name] = epoch + 1
            save_epoch(run.out, run.network, run.meta(epoch + 1, metrics), list(stage.best_files) if improved else [],
                       **resume_payload(stage, optimizer, schedule, state))
            if improved and run.on_best is not None:
                run.on_best()
            tqdm.write(f"{run.label} {stage.name} epoch {epoch - first + 1}: loss {entry['loss']:.4g}, "
                       f"{run.summary(metrics)}, {entry['seconds']:.0f} s" + ("  (best)" if improved else ""),
                       file=sys.stderr)
            if run.patience and epoch + 1 - state["best_epoch"].get(stage.name, 0) >= run.patience:
                break
    except KeyboardInterrupt:
        save_resume()
        print(f"{run.program}: stopped in epoch {state['epoch'] + 1} after step {state['step']}; "
              f"{run.out / RESUME_FILE} written: run the same command again to resume", file=sys.stderr)
        raise SystemExit(130) from None  # the shell's status for a Ctrl-C


def resume_payload(stage: Stage, optimizer: torch.optim.Optimizer, schedule: Schedule,
                   state: dict[str, Any]) -> dict[str, Any]:
    """What last.pt keeps beside the weights: the training state, the stage, the optimiser and the schedule."""
    scheduler = schedule.state_dict()
    return {"train_state": state, "stage": stage.name, "optimizer": optimizer.state_dict(),
            **({"scheduler": scheduler} if scheduler is not None else {})}
