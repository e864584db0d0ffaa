"""Track a finished run's detections again with another tracker, without running the detector again.

    python -m benchbench.run.retrack RUN_DIR tracker=kalman
    python -m benchbench.run.retrack RUN_DIR tracker=frame_flow tracker.detector_sigma_mm=8 --out /tmp/ff8

A run folder holds the detector's (and refiner's) points of every frame (`raw_*` of its
predictions.csv) and its resolved config (`.hydra/config.yaml`). The tracker named is fed those
points frame by frame as the run fed its own, `reset` at each sequence with the frame's scale and
rate; a tracker that wants frames also gets each frame's RoI crop, read and cropped again from the
run's dataset, corruption and RoI exactly as the run did. It writes predictions.csv and
metrics.json (the run's metrics of the new tracked points) into `--out` (default
RUN_DIR/retrack_<tracker>) and prints the ΔD lines of each sequence. A tracker's options are tuned
this way in seconds where each full run repeats the detector; the records stay those of full runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Iterator

import numpy as np
import pandas as pd
import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from benchbench.core.camera import FPS
from benchbench.core.config import build_plugin
from benchbench.core.contracts import Calibration, Tracker
from benchbench.core.frames import frame_points, points_columns, with_full_frame_columns
from benchbench.core.problems import ConfigError
from benchbench.core.registry import PluginError
from benchbench.metrics.sequence import read_frames, text_column
from benchbench.run.pipeline import Loop, WorldTime
from benchbench.run.runner import build_stages, corrupt_all, frame_metrics, limited_samples, make_predict
from benchbench.run.summary import sequence_lines

PROGRAM = "python -m benchbench.run.retrack"


class RetrackError(ValueError):
    """A run folder, or a tracker, that cannot be tracked again; the message names the file or option."""


NEEDED_COLUMNS: tuple[str, ...] = ("source", "sequence", "frame", "time_s", "fps", "mm_per_px", *points_columns("raw"))
"""The columns of a run's per-frame table that tracking it again reads."""


def first_line(exc: BaseException) -> str:
    """An error's message, its first line only."""
    return (str(exc).strip().splitlines() or [type(exc).__name__])[0]


def run_config(run_dir: Path) -> DictConfig:
    """The resolved config a run folder was made with."""
    path = run_dir / ".hydra" / "config.yaml"
    if not path.is_file():
        raise RetrackError(f"{path}: not found (a run folder of python -m benchbench holds it)")
    try:
        config = OmegaConf.load(path)
    except (yaml.YAMLError, OmegaConfBaseException, UnicodeDecodeError) as exc:
        raise RetrackError(f"{path}: not a readable config ({first_line(exc)})") from None
    if not isinstance(config, DictConfig) or any(axis not in config for axis in ("dataset", "corruption", "roi", "detector")):
        raise RetrackError(f"{path}: not a run's config (expected its dataset, corruption, roi and detector)")
    return config


def tracker_from(overrides: list[str]) -> Tracker:
    """The tracker that `tracker=NAME tracker.OPTION=VALUE ...` names."""
    names = [o.split("=", 1)[1] for o in overrides if o.startswith("tracker=")]
    options = [o.removeprefix("tracker.") for o in overrides if o.startswith("tracker.")]
    if len(names) != 1 or len(names) + len(options) != len(overrides):
        raise RetrackError(f"expected one tracker=NAME and its tracker.OPTION=VALUE overrides, got {' '.join(overrides)}")
    try:
        config = OmegaConf.to_container(OmegaConf.from_dotlist(options))
        assert isinstance(config, dict)
        return build_plugin("tracker", {**config, "name": names[0]})
    except OmegaConfBaseException as exc:  # an option the tracker has not, or a value of the wrong type
        raise RetrackError(f"tracker {names[0]!r}: {first_line(exc)}") from None


def crops(cfg: DictConfig) -> Iterator[tuple[str, int, np.ndarray]]:
    """(source, frame, RoI crop) of every sample of the run's data, read, corrupted and cropped as the run did."""
    # nothing is detected here: the refiner and backend are the cheapest (no export, no int8 calibration)
    reading = cfg.copy()
    reading.refiner, reading.backend = {"name": "none"}, {"name": "pytorch"}
    stages = build_stages(reading)
    loop = Loop(roi=stages.roi, detector=stages.detector, tracker=stages.tracker,
                predict=make_predict(stages.detector, stages.backend))
    world = WorldTime()
    corrupted = corrupt_all(limited_samples(stages.dataset, cfg.get("limit")), stages, cfg.corruption.severity, cfg.seed, world)
    for frame in loop.read(corrupted, world):
        yield frame.sample.meta.source, frame.sample.meta.frame, np.asarray(frame.sample.image)


def retrack(run_dir: Path, tracker: Tracker) -> pd.DataFrame:
    """The run's per-frame table with the tracker's points, verdicts and fired rules in place of its own."""
    table = run_dir / "predictions.csv"
    if not table.is_file():
        raise RetrackError(f"{table}: not found (the run wrote no per-frame table)")
    try:
        frames = read_frames(table)
    except (ValueError, UnicodeDecodeError) as exc:  # pandas' parser errors are ValueErrors
        raise RetrackError(f"{table}: not a per-frame table ({first_line(exc)})") from None
    missing = [c for c in NEEDED_COLUMNS if c not in frames.columns]
    if missing:
        raise RetrackError(f"{table}: not a run's per-frame table (no column {', '.join(missing)})")
    images = crops(run_config(run_dir)) if tracker.wants_frames else None
    raw = frame_points(frames, "raw")
    sequence = text_column(frames, "sequence")
    points, verdicts, fired = [], [], []
    for k, row in enumerate(frames.itertuples(index=False)):
        if k == 0 or sequence[k] == "" or sequence[k] != sequence[k - 1]:
            fps = float(row.fps) if np.isfinite(row.fps) else FPS
            tracker.reset(Calibration(mm_per_px=float(row.mm_per_px), fps=fps))
        if images is None:
            step = tracker.update(raw[k], float(row.time_s))
        else:
            source, number, crop = next(images, (None, None, None))
            if source != row.source or number != row.frame:
                raise RetrackError(f"{table}: row {k} is frame {row.frame} of {row.source}, but the run's data now "
                                   f"gives {'nothing' if source is None else f'frame {number} of {source}'} there")
            step = tracker.update(raw[k], float(row.time_s), frame=crop)
        points.append(np.asarray(step.points, dtype=np.float64).reshape(6))
        verdicts.append(step.verdict)
        fired.append(";".join(step.fired_rules))
    out = frames.drop(columns=[c for c in frames.columns if "_full_" in c])
    out[points_columns("pred")] = np.array(points) if points else np.empty((0, 6))
    out["verdict"], out["fired_rules"] = verdicts, fired
    return with_full_frame_columns(out)


def main(argv: list[str] | None = None) -> int:
    """Track a run folder's detections again; returns the exit status."""
    parser = argparse.ArgumentParser(prog=PROGRAM, description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path, help="a run folder (results/runs/<time>_...)")
    parser.add_argument("overrides", nargs="+", help="tracker=NAME, then its tracker.OPTION=VALUE")
    parser.add_argument("--out", type=Path, help="folder for predictions.csv and metrics.json "
                        "(default: RUN_DIR/retrack_<tracker>)")
    args = parser.parse_args(argv)
    try:
        tracker = tracker_from(args.overrides)
        frames = retrack(args.run_dir, tracker)
    except (RetrackError, ConfigError, PluginError, FileNotFoundError) as exc:
        print(f"{PROGRAM}: {exc}", file=sys.stderr)
        return 2
    metrics = frame_metrics(frames)
    out = args.out or args.run_dir / f"retrack_{tracker.config.name}"
    shown = [f"  {name}  {metrics[name]:.4g}" for name in ("disp_drmse_mm", "disp_drmse_mm.raw", "disp_gain",
                                                          "disp_gain.ci", "bin_0_1.mean3") if name in metrics]
    # printed before anything is written, so that a folder that cannot be written loses nothing
    print("\n".join([f"tracker {tracker.config.name} on the detections of {args.run_dir}", *shown, *sequence_lines(metrics)]))
    try:
        out.mkdir(parents=True, exist_ok=True)
        frames.to_csv(out / "predictions.csv", index=False)
        (out / "metrics.json").write_text(json.dumps(metrics, indent=1, sort_keys=True) + "\n")
    except OSError as exc:
        print(f"{PROGRAM}: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"  wrote {out / 'predictions.csv'}, {out / 'metrics.json'}")
    return 0

if __name__ == "__main__":
    sys.exit(main())
