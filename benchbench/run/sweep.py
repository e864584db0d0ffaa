"""A Hydra callback showing a progress bar over the runs of a sweep, with each run's status."""

from __future__ import annotations

import math
from typing import Any

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.utils import JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig
from tqdm import tqdm


def sweep_size(overrides: list[str]) -> int:
    """Number of runs in the cross-product of a multirun's command-line overrides."""
    parsed = OverridesParser.create().parse_overrides(overrides)
    return math.prod(len(list(o.sweep_iterator())) if o.is_sweep_override() else 1 for o in parsed)


class SweepProgress(Callback):
    """tqdm bar over a multirun's jobs; counts ok / failed / unavailable / skipped runs."""

    def __init__(self) -> None:
        self.bar: tqdm | None = None
        self.counts: dict[str, int] = {}

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        """Open the bar with the size of the sweep."""
        params = config.hydra.sweeper.get("params") or {}
        # Command-line overrides win over an experiment's sweeper params for the same key.
        overrides = dict(override.split("=", 1) for override in config.hydra.overrides.task if "=" in override)
        total = sweep_size([f"{k}={v}" for k, v in {**params, **overrides}.items()])
        self.bar = tqdm(total=total, desc="sweep", unit="run")

    def on_job_end(self, config: DictConfig, job_return: Any, **kwargs: Any) -> None:
        """Advance the bar and show the tally of statuses."""
        if self.bar is None:
            return
        record = job_return.return_value if job_return.status == JobStatus.COMPLETED else None
        if not isinstance(record, dict):
            status = "failed"
        else:
            status = "skipped" if record.get("skipped") else record.get("status", "failed")
        self.counts[status] = self.counts.get(status, 0) + 1
        self.bar.set_postfix(self.counts)
        self.bar.update(1)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        """Close the bar."""
        if self.bar is not None:
            self.bar.close()
