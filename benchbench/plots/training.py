"""Training curves: the validation error and the 0–1 px share per epoch, from training checkpoints."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from benchbench.nn.safe_load import load_weights_only  # noqa: E402
from benchbench.visual.figures import save_figure  # noqa: E402


def training_history(path: str | Path) -> list[dict[str, Any]]:
    """The per-epoch history (epoch, lr, val metrics) a training run keeps in its last.pt."""
    state = load_weights_only(path).get("train_state")
    if not isinstance(state, dict) or not state.get("history"):
        raise ValueError(f"{path} holds no training history (expected the last.pt of a benchbench.train run)")
    return list(state["history"])


def plot_training(runs: list[tuple[str, list[dict[str, Any]]]], out: str | Path) -> list[Path]:
    """Validation mean x-error (px) and 0–1 px share of mean3 (%) per epoch, runs one after another."""
    figure, (error, share) = plt.subplots(2, 1, figsize=(7.0, 5.5), sharex=True)
    start = 0
    for label, history in runs:
        epochs = [start + h["epoch"] for h in history]
        error.plot(epochs, [h["val"]["err_px_mean.mean3"] for h in history], marker=".", label=label)
        share.plot(epochs, [100 * h["val"]["bin_0_1.mean3"] for h in history], marker=".", label=label)
        start = epochs[-1]
    error.set_ylabel("validation mean x-error (px)")
    share.set_ylabel("validation mean3 in 0–1 px (%)")
    share.set_xlabel("epoch")
    share.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
    share.set_xlim(0.5, start + 0.5)  # half an epoch either side: whole-epoch ticks even for a run of one epoch
    for axes in (error, share):
        axes.grid(alpha=0.3)
    error.legend()
    written = save_figure(figure, out)
    plt.close(figure)
    return written
