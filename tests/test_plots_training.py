"""Training curves from a training run's last.pt: the command writes PDF, SVG and PNG with labelled axes."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from benchbench.plots.__main__ import main
from benchbench.plots.training import training_history
from support.figures import assert_figure_files


def write_last(path: Path, errors: list[float]) -> Path:
    """A last.pt as benchbench.train writes it, with one history entry per validation error."""
    history = [{"epoch": k + 1, "stage": "integral", "lr": 1e-3, "loss": 0.1,
                "val": {"err_px_mean.mean3": e, "bin_0_1.mean3": 1 / (1 + e)}} for k, e in enumerate(errors)]
    torch.save({"state_dict": {}, "train_state": {"epoch": len(errors), "history": history}}, path)
    return path


def test_training_curves_of_two_phases(tmp_path: Path) -> None:
    first = write_last(tmp_path / "a.pt", [3.0, 2.5, 2.2])
    second = write_last(tmp_path / "b.pt", [2.1, 2.0])
    assert [h["val"]["err_px_mean.mean3"] for h in training_history(second)] == [2.1, 2.0]
    assert main(["training", str(first), str(second), "--label", "phase A", "--out", str(tmp_path / "curve.png")]) == 0
    assert_figure_files(tmp_path / "curve", ["validation mean x-error (px)", "epoch", "phase A", "b"])


def test_a_file_without_history_is_named(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "weights.pt"
    torch.save({"state_dict": {}}, path)
    assert main(["training", str(path), "--out", str(tmp_path / "curve.png")]) == 2
    assert "weights.pt holds no training history" in capsys.readouterr().err
