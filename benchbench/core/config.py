"""Hydra configuration: the run schema and every plugin's defaults in the ConfigStore."""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from benchbench.core.contracts import Plugin
from benchbench.core.ranges import ConfigProblem, at_least, between, found, positive, raise_if_any
from benchbench.core.registry import AXES, LoadedPlugin, PluginError, load_plugins


MAX_BATCH = 4096
"""The most images of one detector call (batch_size, speed.batch): far beyond a CPU's or GPU's useful batch, so
that a value that would need terabytes fails before the run, not at its end."""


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


def plugin_node(loaded: LoadedPlugin) -> DictConfig:
    """A plugin's defaults as a typed config node with its entry-point name filled in."""
    assert loaded.cls is not None
    node = OmegaConf.structured(loaded.cls.Config)
    node.name = loaded.ref.name
    return node


def register_configs(warn: bool = True) -> list[LoadedPlugin]:
    """Store the run schema and the defaults of every loadable plugin in Hydra's ConfigStore."""
    store = ConfigStore.instance()
    store.store(name="benchbench_schema", node=RunSchema)
    loaded = load_plugins()
    for plugin in loaded:
        if plugin.cls is not None:
            try:
                store.store(group=plugin.ref.axis, name=plugin.ref.name, node=plugin_node(plugin))
            except Exception as exc:  # omegaconf's errors of a Config it cannot type: that plugin is broken, not the run
                plugin.cls, plugin.error = None, f"its Config is not a valid config ({type(exc).__name__}: {first_line(exc)})"
        if plugin.cls is None and warn:
            print(f"benchbench: {plugin.ref.describe()} failed to load: {plugin.error}", file=sys.stderr)
    return loaded


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message (omegaconf's run on with full_key and object_type lines)."""
    return (str(exc).strip().splitlines() or [""])[0]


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


def unknown_options(axis: str, node: DictConfig) -> list[ConfigProblem]:
    """Options a run gives its plugin that the plugin's Config has not (`+detector.wieghts=...`, else ignored)."""
    from benchbench.core.registry import get_plugin_class

    options = [option.name for option in dataclasses.fields(get_plugin_class(axis, node.name).Config)]
    return [ConfigProblem(f"{axis}.{key}", node.get(key), f"an option of {axis} {node.name!r}: {', '.join(options)}")
            for key in node if key not in options]


def config_problems(axis: str, config: Any) -> list[ConfigProblem]:
    """A plugin config's values out of range, keyed under its axis."""
    # a third-party Config that is a plain dataclass, not a PluginConfig, has no ranges to check
    check = getattr(config, "check", None)
    return [p.under(axis) for p in check()] if check is not None else []


def option_defaults(axis: str, name: str) -> dict[str, Any]:
    """The default of each option of a plugin's Config, by option name; {} where no such plugin loads here.

    What a record or checkpoint written before an option existed ran at.
    """
    from benchbench.core.registry import get_plugin_class

    try:
        config = get_plugin_class(axis, name).Config
    except PluginError:
        return {}
    defaults = {}
    for option in dataclasses.fields(config):
        if option.default_factory is not dataclasses.MISSING:
            defaults[option.name] = option.default_factory()
        elif option.default is not dataclasses.MISSING:
            defaults[option.name] = option.default
    return defaults


def typed_config(axis: str, cfg: DictConfig | dict[str, Any]) -> Any:
    """The typed config of the plugin a config node names: its Config dataclass with the node merged in."""
    from benchbench.core.registry import get_plugin_class

    node = cfg if isinstance(cfg, DictConfig) else OmegaConf.create(cfg)
    name = node.get("name")
    if not name:
        raise PluginError(f"{axis} config has no 'name'; choose one with {axis}=<name>")
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(get_plugin_class(axis, name).Config), node))


def build_plugin(axis: str, cfg: DictConfig | dict[str, Any]) -> Plugin:
    """Instantiate the plugin a config node names, with that node as its typed config, once its values are in range."""
    from benchbench.core.registry import get_plugin_class

    config = typed_config(axis, cfg)
    raise_if_any(config_problems(axis, config))
    return get_plugin_class(axis, config.name)(config)


def unknown_option_message(axis: str, names: Iterable[str], option: str) -> str | None:
    """One line for an AXIS.OPTION=VALUE whose option the Config of a chosen plugin lacks, naming its fields.

    Hydra would advise appending it (+AXIS.OPTION=VALUE), which a typed Config refuses; None where every
    chosen plugin has the option (or none loads here: that is reported elsewhere).
    """
    from benchbench.core.registry import get_plugin_class

    for name in names:
        try:
            config = get_plugin_class(axis, name).Config
        except PluginError:
            continue
        fields = [f.name for f in dataclasses.fields(config)]
        if option not in fields:
            return f"{axis} {name!r} has no option {option!r}; its options: {', '.join(fields)}"
    return None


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
