"""Metrics of tracked sequences: implausibility (Tab. 4), tracker verdicts, displacement error in mm.

Input is the runner's per-frame table (benchbench.core.frames): one row per frame with `sequence`,
`frame`, `time_s`, `fps`, `mm_per_px`, `corner_case` ("" outside marked intervals), the point
columns of `gt` (NaN where unlabelled), `raw` (the detector) and `pred` (the tracker), `verdict`
and `fired_rules`. Names are flat (README.md, "What a run writes"); `<name>@<sequence>` is the same metric on one sequence.

- implausible_rate (and .rule1 … .rule5): share of frames whose RAW detection breaks a rule at
  TH0, counted as the paper's Tab. 4 counts it: by the rule engine run on the raw detections (so a
  frame after an outlier is compared with the last plausible frame, not with the outlier; a frame
  that re-acquires after a long rejection is not counted). The total also counts detections that
  are not finite. It does not depend on the run's tracker.
- corrected_rate, inherited_rate: shares of the run's tracker verdicts.
- disp_rmse_mm, disp_max_mm: RMSE and maximum of |D_pred − D_gt| over labelled frames, D in mm;
  `.raw` the same for the detector's points; `.corner` / `.normal` inside / outside corner cases.
- disp_bias_mm, disp_jitter_mm (and `.raw`): the error's mean, and the RMS of its change from one
  frame to the next over √2 (within each sequence). Jitter is the frame-to-frame noise a smoother
  can remove; a bias or a slow drift of the detector stays in the RMSE whatever the tracker does.
- disp_gain (and `.raw`): the least-squares slope of D_pred (D_raw) on D_gt, each centred on its
  own sequence's mean: 1 where the points follow the wheel's lateral swing in full, below 1 where
  the detector pulls its answers toward a typical position. Like a bias, a gain error stays in the
  RMSE whatever a causal tracker does. Least squares: read it beside implausible_rate, since gross
  outliers dominate it.
- disp_drmse_mm (and `.raw`): the ΔD error, the RMSE of D's error after removing each sequence's
  mean error (its bias); what the monitoring system's output, the change of D, is off by.
  `.normal` / `.corner`: the same over the frames outside / inside corner cases, each part centred
  on its own mean, so that a few gross errors under occluding weeds are told from the precision of
  the ordinary frames.
- disp_gain.ci (and `disp_gain.raw.ci`): half-width of the gain's 95% interval, the frames'
  serial correlation allowed for (benchbench.metrics.delta.slope_half_width). A sequence whose D
  moves too little for its noise has a wide interval: its gain says nothing.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchbench.core.camera import FPS
from benchbench.core.frames import TEXT_COLUMNS, frame_points
from benchbench.core.keypoints import displacement_mm
from benchbench.core.plausibility import NONFINITE, RULES, PlausibilityConfig, RuleEngine
from benchbench.metrics.delta import centred_rmse, slope_half_width

RULE_FLAGS: tuple[str, ...] = tuple(f"implausible.{rule}" for rule in RULES)
TAB4_DELTA_COLUMNS: tuple[str, ...] = (
    # what Tab. 4 leads with: the ΔD error, tracked and raw, and what it is made of
    "disp_drmse_mm", "disp_drmse_mm.raw", "disp_bias_mm", "disp_bias_mm.raw",
    "disp_gain", "disp_gain.ci", "disp_gain.raw", "disp_gain.raw.ci", "disp_jitter_mm", "disp_jitter_mm.raw",
)


def plausibility_config(th: Any = None) -> PlausibilityConfig:
    """A PlausibilityConfig from None (defaults), itself, or anything with some of its fields (a tracker config)."""
    if th is None or type(th) is PlausibilityConfig:
        return th or PlausibilityConfig()
    getter = th.get if isinstance(th, dict) else lambda key, default: getattr(th, key, default)
    defaults = PlausibilityConfig()
    values = {f.name: getter(f.name, getattr(defaults, f.name)) for f in dataclasses.fields(PlausibilityConfig)}
    values["rules"] = list(values["rules"])
    return PlausibilityConfig(**values)


def read_frames(path: str | Path) -> pd.DataFrame:
    """A per-frame table from CSV or Parquet, with empty text columns as "" (not NaN)."""
    path = Path(path)
    frames = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    for column in TEXT_COLUMNS:
        if column in frames:
            frames[column] = frames[column].astype(object).fillna("").astype(str)  # an all-empty column reads as float
    return frames


def text_column(frames: pd.DataFrame, column: str) -> np.ndarray:
    """A text column as a str array ("" where missing or NaN)."""
    if column not in frames:
        return np.full(len(frames), "", dtype=object)
    return frames[column].fillna("").astype(str).to_numpy()


def replay_rules(raw: np.ndarray, times: np.ndarray, mm_per_px: float, fps: float, config: PlausibilityConfig) -> np.ndarray:
    """(N, 6) bool per frame of one sequence: implausible in total, then rule1 … rule5 at TH0."""
    engine = RuleEngine(config)
    engine.reset(mm_per_px, fps)
    flags = np.zeros((len(raw), 1 + len(RULES)), dtype=bool)
    for k, (points, t) in enumerate(zip(raw.tolist(), times.tolist())):
        rejected = engine.step(points, t)[1].rejected
        if rejected:
            flags[k, 0] = True
            for rule in rejected:
                if rule != NONFINITE:
                    flags[k, 1 + RULES.index(rule)] = True
    return flags


def displacements(frames: pd.DataFrame) -> pd.DataFrame:
    """Per frame D in mm of the ground truth, the detection and the tracker: D_gt_mm, D_raw_mm, D_pred_mm."""
    scale = frames["mm_per_px"].to_numpy(dtype=np.float64)
    return pd.DataFrame(
        {f"D_{prefix}_mm": displacement_mm(frame_points(frames, prefix), 1.0) * scale for prefix in ("gt", "raw", "pred")},
        index=frames.index,
    )


def frame_evaluation(frames: pd.DataFrame, th: Any = None) -> pd.DataFrame:
    """Per frame: D in mm of gt/raw/pred, their errors, the corner flag and the implausibility flags."""
    config = plausibility_config(th)
    scale = frames["mm_per_px"].to_numpy(dtype=np.float64)
    d = displacements(frames)
    sequence = text_column(frames, "sequence")
    flags = np.zeros((len(frames), 1 + len(RULES)), dtype=bool)
    times = frames["time_s"].to_numpy(dtype=np.float64)
    raw = frame_points(frames, "raw")
    for name in pd.unique(sequence[sequence != ""]):
        rows = np.flatnonzero(sequence == name)
        rows = rows[np.argsort(frames["frame"].to_numpy()[rows], kind="stable")]
        fps = float(frames["fps"].iloc[rows[0]])
        # a sequence without a frame rate gets the one the runner's tracker got: the paper's camera's
        fps = fps if np.isfinite(fps) and fps > 0 else FPS
        flags[rows] = replay_rules(raw[rows], times[rows], float(scale[rows[0]]), fps, config)
    evaluation = pd.DataFrame(
        {
            "sequence": sequence,
            "corner": text_column(frames, "corner_case") != "",
            "frame": frames["frame"].to_numpy(),
            "verdict": text_column(frames, "verdict"),
            "err_mm": d["D_pred_mm"] - d["D_gt_mm"],
            "err_mm.raw": d["D_raw_mm"] - d["D_gt_mm"],
            "implausible": flags[:, 0],
        },
        index=frames.index,
    )
    evaluation = pd.concat([d, evaluation], axis=1)
    for k, column in enumerate(RULE_FLAGS):
        evaluation[column] = flags[:, 1 + k]
    return evaluation


def error_stats(errors: np.ndarray, suffix: str) -> dict[str, float]:
    """disp_rmse_mm / disp_max_mm with a suffix, over the finite errors; empty if there are none."""
    errors = errors[np.isfinite(errors)]
    if errors.size == 0:
        return {}
    return {
        f"disp_rmse_mm{suffix}": float(np.sqrt(np.mean(errors**2))),
        f"disp_max_mm{suffix}": float(np.max(np.abs(errors))),
    }


def error_bias(errors: np.ndarray, suffix: str) -> dict[str, float]:
    """disp_bias_mm with a suffix: the mean of the finite errors; empty if there are none."""
    errors = errors[np.isfinite(errors)]
    return {f"disp_bias_mm{suffix}": float(np.mean(errors))} if errors.size else {}


def error_dynamics(evaluation: pd.DataFrame, column: str, suffix: str) -> dict[str, float]:
    """disp_bias_mm / disp_jitter_mm with a suffix: mean error, and RMS frame-to-frame change / √2 in sequences."""
    metrics = error_bias(evaluation[column].to_numpy(), suffix)
    steps = [
        np.diff(group.sort_values("frame", kind="stable")[column].to_numpy())
        for name, group in evaluation.groupby("sequence", sort=False) if name
    ]
    steps = np.concatenate(steps) if steps else np.zeros(0)
    steps = steps[np.isfinite(steps)]
    if steps.size:
        metrics[f"disp_jitter_mm{suffix}"] = float(np.sqrt(np.mean(steps**2) / 2.0))
    return metrics


def displacement_gain(evaluation: pd.DataFrame, column: str, suffix: str, by: str = "sequence") -> dict[str, float]:
    """disp_gain with a suffix: slope of D in `column` on D_gt, both centred per `by` group; empty without a swing."""
    truth, found = [], []
    for name, group in evaluation.groupby(by, sort=False):
        pairs = group[["D_gt_mm", column]].to_numpy(dtype=np.float64)
        pairs = pairs[np.isfinite(pairs).all(axis=1)]
        if name and len(pairs) > 1:
            centred = pairs - pairs.mean(axis=0)
            truth.append(centred[:, 0])
            found.append(centred[:, 1])
    if not truth:
        return {}
    truth_all, found_all = np.concatenate(truth), np.concatenate(found)
    swing = float(np.sum(truth_all**2))
    # a still wheel (no variation of D_gt) has no gain to measure
    return {f"disp_gain{suffix}": float(np.sum(truth_all * found_all) / swing)} if swing > 1e-12 else {}


def delta_error(evaluation: pd.DataFrame, column: str, suffix: str) -> dict[str, float]:
    """disp_drmse_mm with a suffix: the RMSE of `column` less each named sequence's mean; empty where none is finite."""
    named = evaluation[evaluation["sequence"] != ""]
    drmse = centred_rmse(named[column].to_numpy(dtype=np.float64), named["sequence"].to_numpy())
    return {f"disp_drmse_mm{suffix}": drmse} if np.isfinite(drmse) else {}


def delta_metrics(evaluation: pd.DataFrame, column: str, displacement: str, suffix: str) -> dict[str, float]:
    """disp_drmse_mm and disp_gain.ci with a suffix, over the frames of named sequences; empty where not measurable."""
    ordered = evaluation[evaluation["sequence"] != ""].sort_values(["sequence", "frame"], kind="stable")
    groups = ordered["sequence"].to_numpy()
    metrics = delta_error(ordered, column, suffix)
    pairs = ordered[["D_gt_mm", displacement]].to_numpy(dtype=np.float64)
    finite = np.isfinite(pairs).all(axis=1)
    half_width = slope_half_width(pairs[finite, 0], pairs[finite, 1], groups[finite]) if finite.any() else float("nan")
    if np.isfinite(half_width):
        metrics[f"disp_gain{suffix}.ci"] = half_width
    return metrics


def summarize(evaluation: pd.DataFrame) -> dict[str, float]:
    """The flat metrics of a set of evaluated frames (frame_evaluation rows)."""
    metrics: dict[str, float] = {}
    in_sequence = evaluation["sequence"].to_numpy() != ""
    if in_sequence.any():
        flags = evaluation[in_sequence]
        metrics["implausible_count"] = float(flags["implausible"].sum())
        metrics["implausible_rate"] = float(flags["implausible"].mean())
        for rule, column in zip(RULES, RULE_FLAGS):
            metrics[f"implausible_rate.{rule}"] = float(flags[column].mean())
    if len(evaluation):
        verdict = evaluation["verdict"].to_numpy()
        metrics["corrected_rate"] = float(np.mean(verdict == "corrected"))
        metrics["inherited_rate"] = float(np.mean(verdict == "inherited"))
    corner = evaluation["corner"].to_numpy()
    for column, displacement, suffix in (("err_mm", "D_pred_mm", ""), ("err_mm.raw", "D_raw_mm", ".raw")):
        errors = evaluation[column].to_numpy()
        metrics.update(error_stats(errors, suffix))
        metrics.update(error_dynamics(evaluation, column, suffix))
        metrics.update(displacement_gain(evaluation, displacement, suffix))
        metrics.update(delta_metrics(evaluation, column, displacement, suffix))
        metrics.update(error_stats(errors[corner], f"{suffix}.corner"))
        metrics.update(error_stats(errors[~corner], f"{suffix}.normal"))
        # each part centred on its own mean: what ΔD is worth away from the corner cases, and in them
        metrics.update(delta_error(evaluation[corner], column, f"{suffix}.corner"))
        metrics.update(delta_error(evaluation[~corner], column, f"{suffix}.normal"))
    return metrics


def sequence_metrics(frames: pd.DataFrame, th: Any = None) -> dict[str, float]:
    """The sequence metrics of a run over all frames, and `<name>@<sequence>` for each sequence."""
    evaluation = frame_evaluation(frames, th)
    metrics = summarize(evaluation)
    for name, group in evaluation.groupby("sequence", sort=False):
        if name:
            metrics[f"n_frames@{name}"] = float(len(group))
            metrics.update({f"{key}@{name}": value for key, value in summarize(group).items()})
    return metrics


def implausibility_table(metrics: dict[str, float]) -> pd.DataFrame:
    """Tab. 4 from a run's metrics: per sequence frames, the ΔD error first, then the paper's implausibility by rule."""
    names = sorted({key.split("@", 1)[1] for key in metrics if key.startswith("n_frames@")})
    columns = ["n_frames", *TAB4_DELTA_COLUMNS, "implausible_count", "implausible_rate"]
    columns += [f"implausible_rate.{r}" for r in RULES] + ["corrected_rate", "inherited_rate", "disp_rmse_mm", "disp_rmse_mm.raw"]
    rows = [{column: metrics.get(f"{column}@{name}", np.nan) for column in columns} for name in names]
    return pd.DataFrame(rows, index=pd.Index(names, name="sequence"), columns=columns)
