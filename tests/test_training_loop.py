"""The one training loop: a run stopped within an epoch resumes to the weights of a run never stopped, the best
checkpoint follows the selection figure, and resume files of one-stage runs keep resuming."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from benchbench.nn.checkpoints import CheckpointMeta, read_checkpoint
from benchbench.training.epochs import read_resume
from benchbench.training.loop import MEAN_X_ERROR, Run, Selection, Stage, stage_keyed, train_loop
from benchbench.training.schedule import DecaySchedule, StepDecay

X = np.random.default_rng(0).normal(size=(40, 2)).astype(np.float32)
Y = X @ np.float32([[1.5], [-2.0]])


def line_fit(out: Path, stop: tuple[int, int] | None = None, epochs: int = 3) -> tuple[torch.nn.Linear, dict]:
    """Least squares on 40 points in batches of 8, with noise drawn per batch; returns the network and its state.

    `stop` (epoch, batch): Ctrl-C arrives while that batch is being made.
    """
    torch.manual_seed(0)
    net = torch.nn.Linear(2, 1)

    def batches(epoch: int, order: list[np.ndarray], first: int):
        for number, index in enumerate(order, start=first):
            if (epoch, number) == stop:
                raise KeyboardInterrupt
            noise = np.random.default_rng([0, epoch, number]).normal(0, 0.01, (len(index), 1)).astype(np.float32)
            yield torch.from_numpy(X[index]), torch.from_numpy(Y[index] + noise)

    def validate() -> dict[str, float]:
        with torch.no_grad():
            return {"err_px_mean.mean3": float((net(torch.from_numpy(X)) - torch.from_numpy(Y)).abs().mean())}

    def fit() -> list[torch.nn.Parameter]:
        net.train()
        return list(net.parameters())

    run = Run(program="test", label="line", out=out, network=net, plugin="line", data_fingerprint="xy",
              samples=len(X), batch_size=8, batches=batches, optimizer=lambda p: torch.optim.Adam(p, lr=0.05),
              schedule=lambda optimizer, stage, state: DecaySchedule(StepDecay(0.05, 0.1, (0.5,)), budgeted=False),
              meta=lambda epoch, metrics: CheckpointMeta(plugin="line", network_class="", input_shape=(1, 1, 2),
                                                         data_fingerprint="xy", epochs=epoch, val_metrics=dict(metrics)),
              selection=MEAN_X_ERROR, summary=lambda m: f"error {m['err_px_mean.mean3']:.3f}", seed=0,
              checkpoint_s=3600.0)
    out.mkdir(parents=True, exist_ok=True)
    loss = lambda batch: ((net(batch[0]) - batch[1]) ** 2).mean()  # noqa: E731
    state = train_loop(run, [Stage("fit", epochs, loss, validate, fit)], read_resume(out, "test"))
    return net, state


def test_a_run_stopped_within_an_epoch_resumes_to_the_weights_of_one_never_stopped(tmp_path: Path) -> None:
    whole, state = line_fit(tmp_path / "whole")
    assert state["step"] == 15 and state["epoch"] == 3 and len(state["history"]) == 3
    with pytest.raises(SystemExit, match="130"):
        line_fit(tmp_path / "stopped", stop=(1, 2))  # Ctrl-C two steps into the second epoch
    stopped = read_checkpoint(tmp_path / "stopped" / "last.pt")["train_state"]
    assert (stopped["epoch"], stopped["epoch_step"], stopped["step"]) == (1, 2, 7)
    resumed, again = line_fit(tmp_path / "stopped")
    assert again["step"] == 15
    assert torch.equal(resumed.weight, whole.weight) and torch.equal(resumed.bias, whole.bias)
    best = read_checkpoint(tmp_path / "whole" / "best.pt")["meta"]["val_metrics"]["err_px_mean.mean3"]
    assert best == min(h["val"]["err_px_mean.mean3"] for h in state["history"])
    assert [h["lr"] for h in state["history"]] == pytest.approx([0.05, 0.05, 0.005])  # drop at epoch 2 of 3


def test_the_selection_keeps_the_lower_or_the_higher_figure() -> None:
    assert MEAN_X_ERROR.better({"err_px_mean.mean3": 1.0}, {"err_px_mean.mean3": 2.0})
    assert not MEAN_X_ERROR.better({"err_px_mean.mean3": 2.0}, {"err_px_mean.mean3": 2.0})
    hits = Selection("val_hit_rate", higher_is_better=True)
    assert hits.better({"val_hit_rate": 0.9}, {"val_hit_rate": 0.8}) and hits.better({"val_hit_rate": 0.1}, None)


def test_resume_states_of_one_stage_runs_with_unkeyed_figures_are_keyed_by_their_stage() -> None:
    refiner = {"epoch": 3, "step": 90, "spent": 120.5, "best": {"err_px_mean.mean3": 1.4}, "history": [{"epoch": 1}]}
    state = stage_keyed(refiner, "refiner", MEAN_X_ERROR)
    assert state["spent"] == {"refiner": 120.5} and state["best"] == {"refiner": {"err_px_mean.mean3": 1.4}}
    assert state["epoch_step"] == 0 and state["history"] == [{"epoch": 1}]
    roi = {"epoch": 2, "best": 0.97, "best_epoch": 2, "history": []}
    state = stage_keyed(roi, "roi", Selection("val_hit_rate", higher_is_better=True))
    assert state["best"] == {"roi": {"val_hit_rate": 0.97}} and state["best_epoch"] == {"roi": 2} and state["step"] == 0
    keyed = {"epoch": 1, "step": 5, "epoch_step": 0, "spent": {"heatmap": 3.0}, "best": {"heatmap": {"a": 1.0}},
             "history": []}
    assert stage_keyed(keyed, "heatmap", MEAN_X_ERROR)["best"] == keyed["best"]
