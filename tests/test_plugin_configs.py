"""An outside plugin whose Config OmegaConf cannot type breaks only itself: other runs go on, naming it is one
line naming the plugin, its distribution and the field's problem."""

from __future__ import annotations

from pathlib import Path

import pytest

from support.inprocess import install_plugins, run_once

SOURCE = """
from dataclasses import dataclass, field

import numpy as np
from benchbench.core.contracts import Detector, PluginConfig


@dataclass
class UntypableConfig(PluginConfig):
    anything: object = field(default_factory=object)  # no config type holds an arbitrary object


class Untypable(Detector):
    Config = UntypableConfig

    def predict(self, images):
        return np.zeros((len(images), 3, 2), np.float32)
"""


@pytest.fixture
def untypable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The detector above as the distribution untypable-plugins 0.1.0."""
    install_plugins(tmp_path, monkeypatch, "untypable_plugins", SOURCE, {"benchbench.detectors": {"untypable": "Untypable"}},
                    distribution="untypable-plugins")


def test_a_run_not_naming_the_plugin_runs(untypable: None, labelme_root: Path, tmp_path: Path) -> None:
    record = run_once(tmp_path / "results", "dataset=labelme", f"dataset.root={labelme_root}", "dataset.split=test",
                      "detector=template_line", "tracker=none")
    assert record.status == "ok", record.error


def test_naming_the_plugin_is_one_line_naming_it(untypable: None, monkeypatch: pytest.MonkeyPatch,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from benchbench.run.__main__ import main

    monkeypatch.setattr("sys.argv", ["benchbench", "detector=untypable"])
    assert main() == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("benchbench: detector 'untypable' (untypable-plugins 0.1.0) failed to load: its Config "
                              "is not a valid config ("), err
    assert all("Traceback" not in line for line in err)
