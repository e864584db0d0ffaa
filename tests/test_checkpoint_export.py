"""Shipped weights name no folder of the machine that trained them: export_weights puts <cache> and ~ in their place."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from benchbench.nn.checkpoints import CheckpointMeta, export_weights, read_checkpoint, save_checkpoint
from benchbench.nn.lightpointnet import LightPointNet


def test_exported_weights_keep_their_tensors_and_name_no_folder_of_the_training_machine(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    cache = tmp_path / "cache"
    monkeypatch.setenv("BENCHBENCH_CACHE", str(cache))
    run = cache / "train" / "lpn"
    command = f"python -m benchbench.train detector=lightpointnet init={cache}/train/a/best.pt out={run}"
    meta = CheckpointMeta(plugin="lightpointnet", network_class="", input_shape=(3, 256, 256),
                          train={"command": command, "config": {"out": str(run), "init": f"{Path.home()}/w.pt"}})
    network = LightPointNet().eval()
    shipped = export_weights(save_checkpoint(run / "best.pt", network, meta), tmp_path / "shipped.pt")
    payload = read_checkpoint(shipped)
    assert str(tmp_path) not in str(payload["meta"]) and str(Path.home()) + "/" not in str(payload["meta"])
    assert payload["meta"]["train"]["command"] == ("python -m benchbench.train detector=lightpointnet "
                                                   "init=<cache>/train/a/best.pt out=<cache>/train/lpn")
    assert payload["meta"]["train"]["config"] == {"out": "<cache>/train/lpn", "init": "~/w.pt"}
    assert all(torch.equal(value.float(), network.state_dict()[name].half().float())
               for name, value in payload["state_dict"].items() if value.is_floating_point())
