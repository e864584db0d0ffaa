"""python -m benchbench.list: every installed plugin with its group, distribution and version."""

from __future__ import annotations

import argparse
import sys

from benchbench.core.registry import AXES, PluginError, load_plugins


def format_plugins(axis: str | None = None) -> tuple[str, int]:
    """The plugin table as text, and how many plugins failed to load."""
    loaded = load_plugins(axis)
    rows = [
        (p.ref.group, p.ref.name, p.ref.distribution, p.ref.version, "ok" if p.cls else f"FAILED: {p.error}")
        for p in loaded
    ]
    header = ("group", "name", "distribution", "version", "status")
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(4)]
    lines = ["  ".join(str(v).ljust(w) for v, w in zip(r[:4], widths)) + "  " + r[4] for r in [header, *rows]]
    return "\n".join(lines), sum(p.cls is None for p in loaded)


def main(argv: list[str] | None = None) -> int:
    """Print the plugin table; exit 1 if any plugin failed to load."""
    parser = argparse.ArgumentParser(
        prog="python -m benchbench.list",
        description="List every benchbench plugin found through entry points, with the group, "
        "distribution and version that registers it. A plugin that fails to import is listed "
        "with its error; the others still load.",
    )
    parser.add_argument("axis", nargs="?", choices=list(AXES), help="only this axis (default: all)")
    args = parser.parse_args(argv)
    try:
        text, failed = format_plugins(args.axis)
    except PluginError as exc:
        print(f"benchbench: {exc}", file=sys.stderr)
        return 2
    print(text)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
