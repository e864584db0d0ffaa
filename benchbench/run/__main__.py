"""python -m benchbench: run the benchmark over the cross-product of its axes (Hydra)."""

from __future__ import annotations

import importlib
import logging
import os
import sys
from pathlib import Path
from typing import Any

from benchbench.core.registry import AXES, PIPELINE_AXES, LoadedPlugin, PluginError, unknown_name_message
from benchbench.run.schema import OutputConfig, RunSchema, default_choices, register_configs

CONF_DIR = Path(importlib.import_module("benchbench_conf").__file__).resolve().parent
"""conf/ of the project, installed as the package benchbench_conf."""

HELP = """\
usage: python -m benchbench [AXIS=NAME ...] [KEY=VALUE ...] [-m] [--cfg job] [--help]
       benchbench [AXIS=NAME ...] ...    (the same; `benchbench report|train|list|data|plots|... ARGS`
                                          runs the other programs)

Runs point detection and tracking on a dataset and writes one JSON record per run
(<output.dir>/records/<key>.json) and a run folder with its per-frame predictions
(<output.dir>/runs/<time>_<detector>_<tracker>_<corruption>_p<pid>/predictions.csv).

Axes (one plugin each; `python -m benchbench.list` shows every installed plugin):
{axes}
Each plugin's own options are AXIS.OPTION=VALUE, e.g. corruption.severity=5.

Run options:
  seed={seed:<13}seed of every random choice (corruptions, data)
  limit=N           use the first N samples only
  batch_size={batch_size:<7}images per detector call
  force=true        rerun even if an ok record with the same key exists (default: skip it);
                    a failed rerun keeps the ok record and is recorded beside it (<key>.failed.json)
  output.dir=DIR    where records and run folders go (default: {output_dir})
  output.video=true also write a video of the tracked points (sequences)
  speed.enabled=false  skip the latency / throughput measurement

Presets (conf/experiment/, a sweep each; run with -m):
{presets}

Pipelines (conf/pipeline/, a whole pipeline by one name):
{pipelines}

Hydra:
  -m, --multirun    sweep the cross-product of comma-separated values
  --cfg job         print the resolved config and exit
  --hydra-help      Hydra's own options
  -sc install=bash  shell completion of overrides (eval "$(benchbench -sc install=bash)")

Examples:
  python -m benchbench detector=lightpointnet corruption=fog corruption.severity=3
  python -m benchbench -m detector=lightpointnet,template_line corruption=none,mixed
  python -m benchbench dataset=labelme dataset.root=/data/wheel dataset.split=test
  python -m benchbench dataset=synthetic_sequences tracker=rule_engine,kalman -m
  python -m benchbench.report results      # tables from every record under results/
"""


AXIS_ROLES: dict[str, str] = {
    "dataset": "where the images come from",
    "corruption": "what harsh conditions do to them",
    "roi": "how full frames are cropped",
    "detector": "finds P_w, P_r1, P_r2 per frame",
    "refiner": "moves the points by the full-resolution crop",
    "backend": "runs a learned detector",
    "tracker": "checks and corrects over time",
}
"""What each axis does in the pipeline, for the help text."""


def axes_help() -> str:
    """One line per axis in pipeline order: its role and the plugin config.yaml runs by default."""
    defaults = default_choices(CONF_DIR)
    return "\n".join(f"  {axis + '=NAME':<18}{AXIS_ROLES[axis]:<46}(default: {', '.join(defaults[axis])})"
                     for axis in PIPELINE_AXES)


def help_text() -> str:
    """The command's help, its defaults read from config.yaml and the run schema."""
    return HELP.format(axes=axes_help(), presets=presets(), pipelines=presets("pipeline"), seed=RunSchema.seed, batch_size=RunSchema.batch_size,
                       output_dir=OutputConfig.dir)


def presets(group: str = "experiment") -> str:
    """One line per preset of a config group (conf/<group>/): its name and the first comment line of its YAML."""
    lines = []
    for path in sorted((CONF_DIR / group).glob("*.yaml")):
        comments = [line.lstrip("# ").strip() for line in path.read_text().splitlines() if line.startswith("#")]
        first = next((c for c in comments if c and not c.startswith("@package")), "")
        lines.append(f"  {group}={path.stem:<8} {first}")
    return "\n".join(lines)


def check_overrides(overrides: list[str], loaded: list[LoadedPlugin]) -> str | None:
    """One line naming an unknown or broken plugin chosen on the command line, or an option its Config lacks."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import Glob
    from hydra.errors import HydraException

    try:
        parsed = OverridesParser.create().parse_overrides([o for o in overrides if not o.startswith("-")])
    except HydraException:
        return None  # Hydra reports its own syntax errors
    explicit: dict[str, list[str]] = {}
    for override in parsed:
        axis = override.key_or_group
        if axis not in AXES or override.is_delete() or override.package:
            continue
        plugins = {p.ref.name: p for p in loaded if p.ref.axis == axis}
        value = override.value()
        if isinstance(value, Glob):  # glob(...) picks among the axis's own names, so only broken ones can fail
            chosen = value.filter(sorted(plugins))
            if not chosen:  # Hydra would sweep over nothing and exit 0
                return (f"{override.input_line or axis}: the glob matches no {axis}; "
                        f"available: {', '.join(sorted(plugins)) or '(none installed)'}")
        else:
            chosen = list(override.sweep_iterator()) if override.is_sweep_override() else [value]
        for name in map(str, chosen):
            if name not in plugins:
                return unknown_name_message(axis, name, sorted(plugins))
            if plugins[name].cls is None:
                return f"{plugins[name].ref.describe()} failed to load: {plugins[name].error}"
        explicit[axis] = list(map(str, chosen))
    return misspelt_option(parsed, explicit)


def misspelt_option(parsed: list[Any], explicit: dict[str, list[str]]) -> str | None:
    """One line naming the options of a chosen plugin that an AXIS.OPTION=VALUE override misspells, else None."""
    from benchbench.core.config import unknown_option_message
    from benchbench.run.schema import default_choices

    experiment = next((o.value() for o in parsed if o.key_or_group == "experiment"), None)
    choices = {**default_choices(CONF_DIR, experiment if isinstance(experiment, str) else None), **explicit}
    for override in parsed:
        axis, _, option = override.key_or_group.partition(".")
        # +AXIS.OPTION asks for a new key: the run's own check names the Config's options for it
        if axis in choices and option and not (override.is_add() or override.is_force_add() or override.is_delete()):
            problem = unknown_option_message(axis, choices[axis], option.split(".")[0])
            if problem:
                return problem
    return None


def output_dir_problem(overrides: list[str]) -> str | None:
    """One line where an output.dir given on the command line cannot be a folder (it or a parent is a file), else None."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        parsed = OverridesParser.create().parse_overrides([o for o in overrides if not o.startswith("-")])
    except HydraException:
        return None  # Hydra reports its own syntax errors
    for override in parsed:
        if override.key_or_group != "output.dir" or override.is_delete():
            continue
        values = list(override.sweep_iterator()) if override.is_sweep_override() else [override.value()]
        for value in map(str, values):
            # Hydra makes the run folder under output.dir before any run starts: a file on the way is found here
            blocker = next((p for p in (Path(value), *Path(value).parents) if p.exists()), None)
            if blocker is not None and not blocker.is_dir():
                return f"output.dir={value!r}: expected a folder or a path where one can be made; {blocker} is a file"
    return None


def main() -> int:
    """Parse the command line, run the runs, and return the exit status."""
    argv = sys.argv[1:]
    if "-h" in argv or "--help" in argv:
        print(help_text())
        return 0
    try:
        loaded = register_configs()
    except PluginError as exc:
        print(f"benchbench: {exc}", file=sys.stderr)
        return 2
    problem = check_overrides(argv, loaded) or output_dir_problem(argv)
    if problem:
        print(f"benchbench: {problem}", file=sys.stderr)
        return 2
    # Hydra's parser only takes -m before the overrides; users write it anywhere.
    multirun = [a for a in argv if a in ("-m", "--multirun")]
    sys.argv = [sys.argv[0], *multirun[:1], *(a for a in argv if a not in ("-m", "--multirun"))]
    # the run folders' unique part (conf/config.yaml), set here so that the launcher's workers inherit it
    os.environ["BENCHBENCH_RUN_ID"] = str(os.getpid())
    statuses: list[str] = []

    import hydra
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import DictConfig

    from benchbench.records.record import RunRecord
    from benchbench.run.runner import run
    from benchbench.run.summary import format_summary
    from benchbench.run.sweep import ENDED

    @hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
    def task(cfg: DictConfig) -> RunRecord:
        record = run(cfg, Path(HydraConfig.get().runtime.output_dir))
        statuses.append(record.status)
        if cfg.output.summary:  # logged: to the console and the run folder's benchbench.log
            logging.getLogger("benchbench.run").info(format_summary(record))
        return record

    ENDED.clear()  # the tally of this call's sweep only
    task()
    # `statuses` holds the runs of this process only (a single run, a sweep on Hydra's basic launcher);
    # the sweep callback's tally also counts the jobs that a launcher ran in other processes
    return 1 if "failed" in statuses or ENDED["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
