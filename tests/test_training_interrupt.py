"""A training run stopped by Ctrl-C (SIGINT to its process group, as a terminal sends it) writes last.pt and
resumes from it when the same command is run again."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchbench.nn.checkpoints import read_checkpoint


def train_command(tmp_path: Path, *extra: str) -> list[str]:
    """A quick LightPointNet training on four generated scenes, with augmentation in a worker process."""
    return [sys.executable, "-m", "benchbench.train", "detector=lightpointnet", "profile=quick", "profile.batch_size=2",
            "dataset.n_scenes=4", f"dataset.cache_dir={tmp_path / 'data'}", f"out={tmp_path / 'run'}", *extra]


@pytest.mark.slow
def test_ctrl_c_writes_last_pt_and_the_same_command_resumes(tmp_path: Path) -> None:
    last = tmp_path / "run" / "last.pt"
    process = subprocess.Popen(train_command(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    deadline = time.monotonic() + 300
    while not last.is_file() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert last.is_file(), process.communicate(timeout=60)[1][-2000:]  # written after the first step
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 130, stderr[-2000:]
    assert "last.pt written: run the same command again to resume" in stderr
    stopped = read_checkpoint(last)["train_state"]
    assert stopped["step"] >= 1
    resumed = subprocess.run(train_command(tmp_path, f"profile.max_steps={stopped['step'] + 2}"),
                             capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert f"resuming from {last}" in resumed.stderr
    state = read_checkpoint(last)["train_state"]
    assert state["step"] == stopped["step"] + 2
    assert state["history"][:len(stopped["history"])] == stopped["history"]
