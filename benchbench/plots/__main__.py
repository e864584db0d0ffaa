"""python -m benchbench.plots: pictures of tracked sequences from a run's per-frame predictions."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from omegaconf import OmegaConf

from benchbench.metrics.sequence import read_frames

TABLE_NAMES: tuple[str, ...] = ("predictions.csv", "predictions.parquet")


def find_table(path: Path) -> Path:
    """The per-frame table of a run: the file itself, or predictions.csv / .parquet in a run folder."""
    if path.is_file():
        return path
    for name in TABLE_NAMES:
        if (path / name).is_file():
            return path / name
    raise FileNotFoundError(f"{path} is neither a predictions file nor a run folder holding {' or '.join(TABLE_NAMES)}")


def tracker_label(table: Path) -> str:
    """The tracker's name from the run folder's Hydra config (.hydra/config.yaml), else the file's or folder's name."""
    config = table.parent / ".hydra" / "config.yaml"
    if config.is_file():
        name = OmegaConf.select(OmegaConf.load(config), "tracker.name")
        if name:
            return f"tracker {name}"
    return table.parent.name if table.stem == "predictions" else table.stem


def frame_range(text: str) -> tuple[int, int]:
    """'A:B' -> (A, B), an inclusive frame range."""
    start, _, end = text.partition(":")
    return int(start or 0), int(end or 2**62)


def build_parser() -> argparse.ArgumentParser:
    """The command line of python -m benchbench.plots."""
    parser = argparse.ArgumentParser(prog="python -m benchbench.plots", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    trajectory = commands.add_parser(
        "trajectory",
        help="D(t) with and without tracking and the ground truth (Fig. 11)",
        description="Draw the lateral displacement D over the frames of each sequence: the raw detection "
        "(red), the tracked points of each run given (one line per run, e.g. rule_engine and kalman), the "
        "ground truth (dashed) and the corner-case intervals (shaded). Raw D and ground truth come from "
        "the first run.",
    )
    trajectory.add_argument("runs", nargs="+", type=Path, help="predictions.csv/.parquet files or run folders")
    trajectory.add_argument("--out", type=Path, help="figure to write as .pdf, .svg and .png "
                            "(default: trajectory.* beside the first table)")
    trajectory.add_argument("--sequence", action="append", help="only this sequence (repeatable; default: all)")
    trajectory.add_argument("--frames", type=frame_range, help="frame range A:B (inclusive), e.g. 2700:3000")
    trajectory.add_argument("--label", action="append", help="legend name of each run in order (default: its tracker)")
    trajectory.add_argument("--delta", action="store_true", help="draw ΔD, the system's output: each D less its mean "
                            "over the sequence and its own bias, with each line's ΔD RMSE in its panel's legend")
    curve = commands.add_parser(
        "training", help="validation error per epoch of training runs (their last.pt), one after another",
        description="Draw the validation mean x-error and the 0-1 px share per epoch of one or more "
        "training runs, each given by its last.pt; several runs are drawn one after another, as "
        "successive phases of one training.",
    )
    curve.add_argument("checkpoints", nargs="+", type=Path, help="last.pt of each run, in order")
    curve.add_argument("--out", type=Path, required=True, help="figure to write as .pdf, .svg and .png")
    curve.add_argument("--label", action="append", help="legend name of each run in order (default: its folder)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one plots command; returns the exit status."""
    args = build_parser().parse_args(argv)
    if args.command == "training":
        return training(args)
    from benchbench.plots.trajectory import TrackedRun, plot_trajectory

    try:
        tables = [find_table(path) for path in args.runs]
        labels = args.label or []
        if len(labels) > len(tables):
            raise ValueError(f"{len(labels)} labels for {len(tables)} runs")
        labels += [tracker_label(table) for table in tables[len(labels):]]
        runs = [TrackedRun(frames=read_frames(table), label=label) for table, label in zip(tables, labels)]
        out = args.out or tables[0].parent / "trajectory.png"
        print("\n".join(map(str, plot_trajectory(runs, out, sequences=args.sequence, frame_range=args.frames, delta=args.delta))))
    except (FileNotFoundError, ValueError) as exc:
        print(f"benchbench.plots: {exc}", file=sys.stderr)
        return 2
    return 0


def training(args: argparse.Namespace) -> int:
    """The training command: curves of the given runs."""
    from benchbench.nn.safe_load import CheckpointRefused
    from benchbench.plots.training import plot_training, training_history

    labels = (args.label or []) + [path.parent.name for path in args.checkpoints[len(args.label or []):]]
    try:
        runs = [(label, training_history(path)) for label, path in zip(labels, args.checkpoints)]
    except (CheckpointRefused, ValueError) as exc:
        print(f"benchbench.plots: {exc}", file=sys.stderr)
        return 2
    print("\n".join(map(str, plot_training(runs, args.out))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
