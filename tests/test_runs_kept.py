"""Nothing done is lost: a failing forced rerun keeps the ok record, a key another process is running is
skipped (a lock per key, free again once its holder dies), and runs started together get their own folders."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from benchbench.records.files import record_path
from benchbench.records.record import RunRecord
from benchbench.records.table import load_records
from benchbench.run.locks import lock_path
from support.inprocess import install_plugins, run_once

SOURCE = """
import os

import numpy as np
from benchbench.core.contracts import Detector

EDGES = np.array([[69.5, 160.0], [119.5, 160.0], [179.5, 160.0]], np.float32)


class Flaky(Detector):
    # fails where the environment says so: a rerun of the same key that fails
    def predict(self, images):
        if os.environ.get("FLAKY_FAILS"):
            raise RuntimeError("flaky broke")
        return np.tile(EDGES, (len(images), 1, 1))
"""

HOLD = """
import sys
from benchbench.run.locks import key_lock

with key_lock(sys.argv[1], sys.argv[2]):
    print("held", flush=True)
    sys.stdin.read()
"""


@pytest.fixture
def flaky(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A detector that fails while $FLAKY_FAILS is set, as a third-party distribution."""
    install_plugins(tmp_path, monkeypatch, "flaky_plugins", SOURCE, {"benchbench.detectors": {"flaky": "Flaky"}},
                    distribution="flaky-plugins")


def flaky_run(out: Path, root: Path, *overrides: str) -> RunRecord:
    """One run of the flaky detector on the hand-built LabelMe test split."""
    return run_once(out, "dataset=labelme", f"dataset.root={root}", "dataset.split=test", "detector=flaky", *overrides)


def hold_lock(out: Path, key: str) -> subprocess.Popen:
    """Another process holding the lock of `key` until its stdin closes (or it is killed)."""
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(out), key], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
    return holder


def test_a_failing_forced_rerun_keeps_the_ok_record_and_records_the_failure_beside_it(
        flaky: None, labelme_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "results"
    ok = flaky_run(out, labelme_root)
    assert ok.status == "ok"
    path = record_path(out, ok.key)
    kept = path.read_text()
    monkeypatch.setenv("FLAKY_FAILS", "1")
    failed = flaky_run(out, labelme_root, "force=true")
    assert failed.status == "failed" and failed.key == ok.key and "flaky broke" in failed.error
    assert path.read_text() == kept
    assert failed.kept_ok_record == str(path)
    beside = Path(failed.artifacts["record"])
    assert beside == path.with_name(f"{ok.key}.failed.json")
    assert json.loads(beside.read_text())["error"] == failed.error
    # the report reads the ok record of the key, not the failure beside it
    assert load_records([out])["status"].tolist() == ["ok"]
    # and without force the ok record still counts as done
    assert flaky_run(out, labelme_root).skipped is True


def test_a_key_another_process_is_running_is_skipped(flaky: None, labelme_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    first = flaky_run(out, labelme_root)
    kept = record_path(out, first.key).read_text()
    holder = hold_lock(out, first.key)
    try:
        busy = flaky_run(out, labelme_root, "force=true")
    finally:
        holder.communicate("")
    assert busy.status == "skipped" and busy.skipped is True
    assert busy.skip_reason == f"another process (pid {holder.pid}) is running this key (lock {lock_path(out, first.key)})"
    assert record_path(out, first.key).read_text() == kept
    # released: the forced rerun runs
    again = flaky_run(out, labelme_root, "force=true")
    assert again.status == "ok" and again.finished != first.finished


def test_the_lock_of_a_killed_process_is_taken_over(flaky: None, labelme_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    first = flaky_run(out, labelme_root)
    holder = hold_lock(out, first.key)
    os.kill(holder.pid, signal.SIGKILL)
    holder.wait()
    assert lock_path(out, first.key).read_text().strip() == str(holder.pid)  # the dead holder's file is left
    again = flaky_run(out, labelme_root, "force=true")
    assert again.status == "ok" and not again.skipped


@pytest.mark.slow
def test_two_identical_runs_started_together_run_once_in_their_own_folders(labelme_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    args = ["dataset=labelme", f"dataset.root={labelme_root}", "dataset.split=test", "detector=template_line",
            f"output.dir={out}", "speed.enabled=false"]
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    runs = [subprocess.Popen([sys.executable, "-m", "benchbench", *args], cwd=tmp_path, env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outputs = [r.communicate(timeout=600)[0] for r in runs]
    assert [r.returncode for r in runs] == [0, 0]
    folders = sorted((out / "runs").iterdir())
    assert len(folders) == 2 and {f.name.rsplit("_p", 1)[1] for f in folders} == {str(r.pid) for r in runs}
    # one ran, the other was skipped: busy while the first held the key, or done once it had finished
    assert sum("status: ok" in o for o in outputs) == 1
    assert sum("status: skipped" in o for o in outputs) == 1
    assert len(list(folders[0].glob("predictions.csv")) + list(folders[1].glob("predictions.csv"))) == 1
    [record] = (out / "records").glob("*.json")
    assert json.loads(record.read_text())["status"] == "ok"
