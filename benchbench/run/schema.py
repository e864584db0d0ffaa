"""The runner's Hydra config: the run schema (its own options and one node per axis) and its checks."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from benchbench.config_store import store_plugin_configs
from benchbench.core.config import MAX_BATCH, config_problems, typed_config, unknown_options
from benchbench.core.problems import ConfigProblem, raise_if_any
from benchbench.core.ranges import at_least, between, found, positive
from benchbench.core.registry import AXES, LoadedPlugin


@dataclass
class OutputConfig:
    """Where a run writes and what extra files it produces."""

    dir: str = "results"
    """Records go to <dir>/records/<key>.json, per-run folders to <dir>/runs/."""
    video: bool = False
    """Also write a video of the RoI with the tracked points drawn (sequences)."""
    summary: bool = True
    """Print a summary table at the end of the run."""


@dataclass
class SpeedConfig:
    """How the run measures the speed of its detector."""

    enabled: bool | None = None
    """Unset: measured in a run over the whole dataset, not in one with limit= (a quick look); true or false:
    always or never."""
    warmup: int = 5
    """Untimed calls before timing, of the speed measurement and (at batch 1) of the pipeline's predictor."""
    repeats: int = 30
    batch: int = 16
    budget_s: float = 20.0
    """At most this many seconds of timed calls for the latency, and as many for the throughput."""

    def check(self) -> list[ConfigProblem]:
        """Counts and a budget the measurement can work with."""
        return found(at_least("warmup", self.warmup, 0, integer=True), at_least("repeats", self.repeats, 1, integer=True),
                     between("batch", self.batch, 1, MAX_BATCH, integer=True), positive("budget_s", self.budget_s))

    def wanted(self, limit: int | None) -> bool:
        """Whether a run with this limit measures speed."""
        return self.enabled if self.enabled is not None else not limit


@dataclass
class RunSchema:
    """Top-level keys of a run; each axis holds the chosen plugin's config (its `name` and options)."""

    dataset: Any = MISSING
    corruption: Any = MISSING
    roi: Any = MISSING
    detector: Any = MISSING
    refiner: Any = MISSING
    backend: Any = MISSING
    tracker: Any = MISSING

    seed: int = 0
    force: bool = False
    """Rerun even if an ok record with the same key exists."""
    batch_size: int = 16
    """Stills per detector call; the frames of a sequence go one at a time (batch 1), as a camera delivers them."""
    limit: int | None = None
    """Use only the first N samples of the dataset (quick looks, tests)."""
    output: OutputConfig = field(default_factory=OutputConfig)
    speed: SpeedConfig = field(default_factory=SpeedConfig)


def register_configs(warn: bool = True) -> list[LoadedPlugin]:
    """Store the run schema and the defaults of every loadable plugin in Hydra's ConfigStore."""
    ConfigStore.instance().store(name="benchbench_schema", node=RunSchema)
    return store_plugin_configs(warn)


def run_option_problems(cfg: DictConfig) -> list[ConfigProblem]:
    """The run's own options outside their ranges (seed, batch_size, limit, speed.*)."""
    speed = OmegaConf.to_object(cfg.speed)
    assert isinstance(speed, SpeedConfig)
    return found(
        at_least("seed", cfg.seed, 0, integer=True),
        between("batch_size", cfg.batch_size, 1, MAX_BATCH, integer=True),
        None if cfg.limit is None else at_least("limit", cfg.limit, 1, integer=True),
    ) + [p.under("speed") for p in speed.check()]


def check_run_config(cfg: DictConfig, axes: Iterable[str]) -> None:
    """Raise one ConfigError naming every value of a run's config out of its range, before anything is built."""
    problems = run_option_problems(cfg)
    for axis in axes:
        problems.extend(unknown_options(axis, cfg[axis]))
        problems.extend(config_problems(axis, typed_config(axis, cfg[axis])))
    raise_if_any(problems)


def default_choices(conf_dir: Path, experiment: str | None = None) -> dict[str, list[str]]:
    """The plugins each axis runs where the command line names none: the experiment preset's (its overrides
    and its sweep), else those of config.yaml's defaults list."""
    choices: dict[str, list[str]] = {}
    files = [conf_dir / "config.yaml"]
    if experiment and (conf_dir / "experiment" / f"{experiment}.yaml").is_file():
        files.append(conf_dir / "experiment" / f"{experiment}.yaml")
    for path in files:
        node = OmegaConf.load(path)
        for entry in node.get("defaults", []):
            if isinstance(entry, DictConfig):
                for key, value in entry.items():
                    axis = str(key).removeprefix("override ").removeprefix("/")
                    if axis in AXES and value is not None:
                        choices[axis] = [str(value)]
        sweep = OmegaConf.select(node, "hydra.sweeper.params", default=None) or {}
        for axis, values in sweep.items():
            if axis in AXES:
                choices[str(axis)] = [v.strip() for v in str(values).split(",")]
    return choices
