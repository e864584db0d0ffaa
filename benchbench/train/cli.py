"""python -m benchbench.train detector=NAME | roi=NAME | refiner=NAME [KEY=VALUE ...]: the training commands."""

from __future__ import annotations

import json
import shlex
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from omegaconf import OmegaConf

from benchbench.core.problems import BadInputError, ConfigError
from benchbench.core.registry import PluginError
from benchbench.train.help import command_help
from benchbench.training import detector, refiner, roi
from benchbench.training.overrides import Group, OverrideError, overrides_node

PROGRAM = "python -m benchbench.train"


@dataclass(frozen=True)
class Command:
    """One training command: its config dataclass, what it does with the config, its help's usage and examples."""

    usage: str
    schema: type
    train: Callable[[Any, str], str]
    """(config, the command line) -> what the command prints when it is done."""
    examples: list[str]
    groups: Mapping[str, Group] = field(default_factory=dict)


DETECTOR = Command(
    f"{PROGRAM} detector=NAME [profile=NAME] [KEY=VALUE ...] [--cfg]",
    detector.DetectorTrainConfig,
    lambda config, line: str(detector.train(config, command=line)),
    [f"{PROGRAM} detector=lightpointnet",
     f"{PROGRAM} detector=poseresnet profile=quick out=/tmp/prn",
     f"{PROGRAM} detector=lightpointnet init=plugins/detectors/weights/lightpointnet.pt profile=budget profile.max_minutes=60",
     f"{PROGRAM} detector=lightpointnet dataset=labelme dataset.root=/data/wheel",
     f"{PROGRAM} roi=yolov3_tiny epochs=12      (the RoI network: roi=yolov3_tiny --help)",
     f"{PROGRAM} refiner=patch max_minutes=40   (the point refiner: refiner=patch --help)"],
    detector.DetectorTrainConfig.GROUPS,
)
ROI = Command(
    f"{PROGRAM} roi=yolov3_tiny [KEY=VALUE ...] [--cfg]  (or python -m benchbench.train.roi [KEY=VALUE ...])",
    roi.RoiTrainConfig,
    lambda config, line: json.dumps({k: v for k, v in roi.train(config).items() if k != "history"}),
    ["python -m benchbench.train.roi epochs=5 run_dir=/tmp/roi_run export=/tmp/yolov3_tiny.pt",
     f"{PROGRAM} roi=yolov3_tiny epochs=20 batch=8 dataset.seed=3"],
)
REFINER = Command(
    f"{PROGRAM} refiner=patch [KEY=VALUE ...] [--cfg]",
    refiner.RefinerTrainConfig,
    lambda config, line: str(refiner.train(config, command=line)),
    [f"{PROGRAM} refiner=patch max_minutes=40",
     f"{PROGRAM} refiner=patch patch=80 max_minutes=40 run_dir=/tmp/refiner80"],
)


def command_of(args: list[str]) -> Command:
    """The command an argument list names: roi=... or refiner=... anywhere in it, else the detector trainer."""
    if any(a.startswith("roi=") for a in args):
        return ROI
    if any(a.startswith("refiner=") for a in args):
        return REFINER
    return DETECTOR


def run_command(command: Command, args: list[str], line: str) -> int:
    """Print the help, the resolved config (--cfg), or train; `line` is the command line a checkpoint records."""
    if "-h" in args or "--help" in args:
        print(command_help(command.usage, command.schema, command.groups, command.examples))
        return 0
    show = "--cfg" in args
    args = [a for a in args if a != "--cfg"]
    try:
        node = overrides_node(command.schema, args, command.groups)
    except (OverrideError, PluginError) as exc:
        raise SystemExit(f"{PROGRAM}: {exc}") from None
    if show:
        print(OmegaConf.to_yaml(node))
        return 0
    try:
        print(command.train(OmegaConf.to_object(node), line))
    except (ConfigError, BadInputError) as exc:  # a value or a file the training cannot use: one message, no trace
        raise SystemExit(f"{PROGRAM}: {exc}") from None
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the training command the arguments name."""
    args = list(sys.argv[1:] if argv is None else argv)
    return run_command(command_of(args), args, f"{PROGRAM} " + " ".join(shlex.quote(a) for a in args))
