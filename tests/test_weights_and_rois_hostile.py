"""Weights and RoI boxes from files are checked: a text file as weights, a checkpoint with missing or misshapen
tensors and a sequence's roi_box outside its frame fail the run naming the file and what was expected."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from benchbench.core.registry import get_plugin_class
from benchbench.data.sequence_layout import META
from benchbench.nn.checkpoints import read_checkpoint
from support.inprocess import run_once
from support.sequence_folders import write_sequence

SHIPPED = get_plugin_class("detector", "lightpointnet").shipped_weights


def weights_run(tmp_path: Path, labelme_root: Path, weights: Path) -> dict:
    """A lightpointnet run on the hand-built LabelMe test split with these weights."""
    return run_once(tmp_path / "results", "dataset=labelme", f"dataset.root={labelme_root}", "dataset.split=test",
                    "detector=lightpointnet", f"detector.weights={weights}", "tracker=none")


def edited_checkpoint(path: Path, edit) -> Path:
    """The shipped checkpoint with `edit(state_dict)` applied, saved at `path`."""
    payload = read_checkpoint(SHIPPED)
    edit(payload["state_dict"])
    torch.save(payload, path)
    return path


def test_a_text_file_as_weights_names_the_file(tmp_path: Path, labelme_root: Path) -> None:
    weights = tmp_path / "weights.pt"
    weights.write_text("these are not weights\n")
    record = weights_run(tmp_path, labelme_root, weights)
    assert record.status == "failed"
    assert record.error.startswith(f"CheckpointRefused: checkpoint {weights} is not a readable torch file: ")
    assert "\n" not in record.error


@pytest.mark.parametrize("edit, said", [
    (lambda state: state.pop(next(iter(state))), "Missing key(s)"),
    (lambda state: state.update({k: v[:1] for k, v in list(state.items())[:1]}), "size mismatch"),
])
def test_missing_or_misshapen_tensors_name_the_file(tmp_path: Path, labelme_root: Path, edit, said: str) -> None:
    weights = edited_checkpoint(tmp_path / "edited.pt", edit)
    record = weights_run(tmp_path, labelme_root, weights)
    assert record.status == "failed"
    assert record.error.startswith(f"CheckpointMismatch: checkpoint {weights} does not fit "), record.error
    assert said in record.error and "\n" not in record.error


def test_a_sequence_roi_box_outside_its_frame_names_meta_json(tmp_path: Path) -> None:
    folder = write_sequence(tmp_path / "data" / "seq_a", roi_box=[100, 100, 256, 256])
    record = run_once(tmp_path / "results", "dataset=labelled_sequences", f"dataset.root={tmp_path / 'data'}",
                      "dataset.kind=crop", "detector=template_line", "tracker=none")
    assert record.status == "failed"
    assert f"{folder / META}: roi_box [100, 100, 256, 256] lies outside the 256×256 frame" in record.error
