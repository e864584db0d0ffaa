"""The `benchbench` command: `benchbench run|list|report|train|data|...` as one entry point."""

from __future__ import annotations

import runpy
import sys

COMMANDS: dict[str, str] = {
    "run": "benchbench",
    "list": "benchbench.list",
    "report": "benchbench.report",
    "train": "benchbench.train",
    "data": "benchbench.data",
    "corruptions": "benchbench.corruptions",
    "plots": "benchbench.plots",
}


def main() -> None:
    """Dispatch `benchbench COMMAND ARGS` to `python -m <module> ARGS`."""
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help") or sys.argv[1] not in COMMANDS:
        known = ", ".join(COMMANDS)
        print(f"usage: benchbench COMMAND [ARGS]  (commands: {known}); `benchbench COMMAND --help` for each")
        sys.exit(0 if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help") else 2)
    module = COMMANDS[sys.argv[1]]
    sys.argv = [f"benchbench {sys.argv[1]}", *sys.argv[2:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
