"""A Hydra callback over the runs of a sweep: a progress bar with each run's status, and their tally for the exit status.

Launchers such as joblib (all cores of one machine) and submitit (a SLURM cluster) run the jobs in
other processes, each with a pickled copy of this callback, so a job's status cannot come back through
the callback's memory: each job leaves it in a small file in its own folder, and the launching
process reads these files, while the sweep runs (for the bar) and when it ends (for the tally).
"""

from __future__ import annotations

import json
import math
import threading
import uuid
from collections import Counter
from pathlib import Path
from typing import Any

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.utils import JobReturn, JobStatus
from hydra.errors import HydraException
from hydra.experimental.callback import Callback
from omegaconf import DictConfig
from tqdm import tqdm

from benchbench.core.paths import atomic_path
from benchbench.records.record import SKIPPED, RunRecord

OUTCOME = ".outcome.json"
"""File in each job's folder with the job's status; hidden, so that the record readers pass it by."""

POLL_S = 2.0
"""Seconds between two looks of the launching process at the jobs' outcome files."""

ENDED: Counter[str] = Counter()
"""Statuses of the runs of every sweep that ended in this process; `python -m benchbench` exits 1 if one failed."""


def sweep_size(overrides: list[str]) -> int | None:
    """Number of runs in the cross-product of a multirun's command-line overrides; None where it takes more to tell."""
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
        return math.prod(len(list(o.sweep_iterator())) if o.is_sweep_override() else 1 for o in parsed)
    except HydraException:  # glob(...) over a config group needs Hydra's config loader, which a callback has not
        return None


def job_status(job_return: JobReturn) -> str:
    """A job's status: its record's, "skipped" for a run not run again, "failed" where the task raised."""
    record = job_return.return_value if job_return.status == JobStatus.COMPLETED else None
    if not isinstance(record, RunRecord):
        return "failed"
    return SKIPPED if record.skipped else record.status


def write_outcome(job_dir: Path, sweep_id: str, status: str) -> Path:
    """Leave a job's status in its folder, written atomically as the launching process may read it at any time."""
    path = job_dir / OUTCOME
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps({"sweep": sweep_id, "status": status}))
    return path


def read_outcome(path: Path, sweep_id: str) -> str | None:
    """The status in one outcome file if a job of this sweep wrote it, else None (another sweep's, or unreadable)."""
    try:
        outcome = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(outcome, dict) or outcome.get("sweep") != sweep_id:
        return None
    return str(outcome.get("status", "failed"))


class LiveBar:
    """The bar of a sweep in the launching process, advanced from the jobs' outcome files by a thread."""

    def __init__(self, sweep_dir: Path, sweep_id: str, total: int | None) -> None:
        self.sweep_dir = sweep_dir
        self.sweep_id = sweep_id
        self.statuses: dict[Path, str] = {}
        self.bar = tqdm(total=total, desc="sweep", unit="run")
        self.lock = threading.Lock()
        self.stop = threading.Event()
        # jobs that run elsewhere tell nothing to this process while they run: only their files do
        self.poller = threading.Thread(target=self.poll, name="sweep-progress", daemon=True)
        self.poller.start()

    def refresh(self) -> Counter[str]:
        """Read the outcomes not read yet, update the bar, and return the tally of statuses so far."""
        with self.lock:
            for path in self.sweep_dir.glob(f"*/{OUTCOME}"):
                if path not in self.statuses and (status := read_outcome(path, self.sweep_id)) is not None:
                    self.statuses[path] = status
            counts = Counter(self.statuses.values())
            self.bar.set_postfix(dict(sorted(counts.items())), refresh=False)
            self.bar.update(len(self.statuses) - self.bar.n)
            return counts

    def poll(self) -> None:
        """Refresh every POLL_S seconds until stopped."""
        while not self.stop.wait(POLL_S):
            self.refresh()

    def close(self) -> Counter[str]:
        """Stop the thread, read the last outcomes, close the bar; the final tally."""
        self.stop.set()
        self.poller.join()
        counts = self.refresh()
        self.bar.close()
        return counts


class SweepProgress(Callback):
    """tqdm bar over a multirun's jobs; counts ok / failed / unavailable / skipped runs, wherever they ran."""

    def __init__(self) -> None:
        self.sweep_id = ""
        self.live: LiveBar | None = None
        self.counts: Counter[str] = Counter()

    def __getstate__(self) -> dict[str, Any]:
        """The state a launcher pickles into each job: the sweep's id, without the bar and its thread."""
        # a tqdm bar does not survive pickling (its wrapped stream recurses on unpickling), and a job
        # writes its outcome to a file rather than to a bar
        return {**self.__dict__, "live": None}

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        """Name the sweep for its jobs' outcome files, and open the bar with the size of the sweep."""
        # a sweep folder given on the command line may hold the outcomes of an earlier sweep: the id tells them apart
        self.sweep_id = uuid.uuid4().hex
        params = config.hydra.sweeper.get("params") or {}
        # Command-line overrides win over an experiment's sweeper params for the same key.
        overrides = dict(override.split("=", 1) for override in config.hydra.overrides.task if "=" in override)
        total = sweep_size([f"{k}={v}" for k, v in {**params, **overrides}.items()])
        self.live = LiveBar(Path(str(config.hydra.sweep.dir)).absolute(), self.sweep_id, total)

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        """Leave the job's status in its folder (in the job's process), and refresh the bar where it is shown."""
        if not self.sweep_id:
            return  # a single run: its status is the process's own
        write_outcome(Path(config.hydra.runtime.output_dir), self.sweep_id, job_status(job_return))
        if self.live is not None:
            self.live.refresh()

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        """Close the bar and add the sweep's tally to ENDED."""
        assert self.live is not None, "on_multirun_start opens the bar"
        self.counts = self.live.close()
        self.live = None
        ENDED.update(self.counts)
