"""A run whose plugin exits, or whose record cannot be written, is a failed run and the sweep goes on:
nothing ends as a success without a record, and computed numbers are printed where no record can hold them."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchbench.records.record import RunRecord
from support.inprocess import install_plugins, run_once

SOURCE = """
import sys

import numpy as np
from benchbench.core.contracts import Detector


class Exits(Detector):
    # a plugin that ends the process as a success in the middle of a run
    def predict(self, images):
        sys.exit(0)


class Fixed(Detector):
    def predict(self, images):
        return np.tile(np.array([[69.5, 160.0], [119.5, 160.0], [179.5, 160.0]], np.float32), (len(images), 1, 1))
"""


@pytest.fixture
def plugins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The detectors above as the distribution exiting-plugins 0.1.0."""
    install_plugins(tmp_path, monkeypatch, "exiting_plugins", SOURCE,
                    {"benchbench.detectors": {"exits": "Exits", "fixed": "Fixed"}}, distribution="exiting-plugins")


def labelme_run(out: Path, root: Path, *overrides: str) -> RunRecord:
    """One run on the hand-built LabelMe test split."""
    return run_once(out, "dataset=labelme", f"dataset.root={root}", "dataset.split=test", "tracker=none", *overrides)


def test_a_plugins_sys_exit_is_a_failed_run_with_its_record(plugins: None, labelme_root: Path, tmp_path: Path) -> None:
    record = labelme_run(tmp_path / "results", labelme_root, "detector=exits")
    assert record.status == "failed"
    assert record.error.startswith("SystemExit: 0")
    assert Path(record.artifacts["record"]).is_file()


def test_a_plugins_keyboard_interrupt_still_stops_the_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                         labelme_root: Path) -> None:
    install_plugins(tmp_path, monkeypatch, "interrupting_plugins",
                    "from benchbench.core.contracts import Detector\n\n\nclass Stops(Detector):\n"
                    "    def predict(self, images):\n        raise KeyboardInterrupt\n",
                    {"benchbench.detectors": {"stops": "Stops"}}, distribution="interrupting-plugins")
    with pytest.raises(KeyboardInterrupt):
        labelme_run(tmp_path / "results", labelme_root, "detector=stops")


def test_a_record_that_cannot_be_written_fails_the_run_and_prints_its_numbers(
    plugins: None, labelme_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results"
    out.mkdir()
    (out / "records").write_text("a file where the records folder must be")
    record = labelme_run(out, labelme_root, "detector=fixed")
    assert record.status == "failed"
    assert record.error.startswith(f"record not written under {out / 'records'}: ") and "\n" not in record.error
    assert "record" not in record.artifacts
    assert record.metrics["n_frames"] == 6  # computed, and printed as no record can hold it
    printed = capsys.readouterr().err
    assert "record not written under" in printed and '"n_frames": 6.0' in printed


def test_an_output_dir_that_is_a_file_is_one_line_before_any_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    from benchbench.run.__main__ import main

    (tmp_path / "taken").write_text("a file")
    monkeypatch.setattr("sys.argv", ["benchbench", f"output.dir={tmp_path / 'taken' / 'results'}", "limit=1"])
    assert main() == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"benchbench: output.dir='{tmp_path / 'taken' / 'results'}': expected a folder or a path where "
                   f"one can be made; {tmp_path / 'taken'} is a file")
