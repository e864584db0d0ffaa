"""The `benchbench` command: `benchbench [OVERRIDES]` runs the benchmark as `python -m benchbench` does
(Hydra's options included: `-m`, `--cfg job`, `-sc install=bash`); `benchbench COMMAND ARGS` runs
one of the other programs (`benchbench report results`, `benchbench train detector=...`)."""

from __future__ import annotations

import runpy
import sys

COMMANDS: dict[str, str] = {
    "run": "benchbench.run",
    "list": "benchbench.list",
    "report": "benchbench.report",
    "train": "benchbench.train",
    "checkpoints": "benchbench.nn.checkpoints",
    "data": "benchbench.data",
    "corruptions": "benchbench.plots.corruptions",
    "plots": "benchbench.plots",
    "retrack": "benchbench.run.retrack",
}


def main() -> None:
    """Dispatch `benchbench COMMAND ARGS` to `python -m <module> ARGS`, and anything else to the runner."""
    command = sys.argv[1] if len(sys.argv) > 1 else ""
    # Hydra overrides and options never match a command name, so the runner gets all the rest
    if command in COMMANDS:
        module = COMMANDS[command]
        sys.argv = [f"benchbench {command}", *sys.argv[2:]]
    else:
        module = COMMANDS["run"]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
