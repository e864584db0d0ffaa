"""The per-frame predictions table of a run: one row per frame, points as flat columns; its columns are named here.

Columns: META_COLUMNS (source, sequence, frame, time_s, fps, mm_per_px, corner_case, group), ROI_COLUMNS
(the RoI box in the full frame; all 0 where the image was not cropped), then for each prefix in
PREFIXES and each point `<prefix>_<P>_x`, `<prefix>_<P>_y`; verdict, fired_rules (";"-joined); the
runner adds the points in full-frame pixels, `<prefix>_full_<P>_<axis>`. gt/raw/pred points are in
RoI-crop pixels (what the detector saw); add roi_x/roi_y for full-frame pixels (see
`frame_points(..., full_frame=True)`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from benchbench.core.contracts import Box, Sample, TrackStep
from benchbench.core.keypoints import POINT_NAMES

META_COLUMNS: tuple[str, ...] = ("source", "sequence", "frame", "time_s", "fps", "mm_per_px", "corner_case", "group")
"""What the table says of each frame's sample."""
ROI_COLUMNS: tuple[str, ...] = ("roi_x", "roi_y", "roi_w", "roi_h")
"""The RoI box (x, y, w, h) of each frame in the full frame."""
TEXT_COLUMNS: tuple[str, ...] = ("sequence", "corner_case", "verdict", "fired_rules")
"""Columns of text, "" where empty (a CSV reads them back as NaN)."""
PREFIXES: tuple[str, ...] = ("gt", "raw", "pred")
"""gt: ground truth; raw: the detector's points; pred: the tracker's points."""


def points_columns(prefix: str) -> list[str]:
    """The six column names of one point set, in (P_w x, y, P_r1 x, y, P_r2 x, y) order."""
    return [f"{prefix}_{name}_{axis}" for name in POINT_NAMES for axis in ("x", "y")]


def points_to_columns(prefix: str, points: np.ndarray | None) -> dict[str, float]:
    """One frame's (3, 2) points (or None: NaN) as a dict of its six columns."""
    values = np.full(6, np.nan) if points is None else np.asarray(points, dtype=np.float64).reshape(6)
    return dict(zip(points_columns(prefix), values.tolist()))


def frame_row(sample: Sample, box: Box | None, raw: np.ndarray, step: TrackStep) -> dict[str, Any]:
    """One row of the predictions table: a frame's sample, its RoI box, the detector's and the tracker's points."""
    meta = sample.meta
    row: dict[str, Any] = dict(zip(META_COLUMNS, (
        meta.source, meta.sequence or "", meta.frame, meta.time_s, meta.fps if meta.fps is not None else float("nan"),
        meta.mm_per_px, meta.corner_case or "", meta.group or "",
    )))
    row.update(zip(ROI_COLUMNS, box or (0, 0, 0, 0)))
    row.update(points_to_columns("gt", sample.keypoints))
    row.update(points_to_columns("raw", raw))
    row.update(points_to_columns("pred", step.points))
    row["verdict"] = step.verdict
    row["fired_rules"] = ";".join(step.fired_rules)
    return row


def frame_points(frames: pd.DataFrame, prefix: str, full_frame: bool = False) -> np.ndarray:
    """The (N, 3, 2) float64 points of one prefix; in full-frame pixels if asked (adds roi_x/roi_y)."""
    points = frames[points_columns(prefix)].to_numpy(dtype=np.float64).reshape(-1, 3, 2)
    if full_frame:
        offset = frames[list(ROI_COLUMNS[:2])].to_numpy(dtype=np.float64).reshape(-1, 1, 2)
        points = points + offset
    return points


def full_frame_columns(frames: pd.DataFrame, prefix: str) -> pd.DataFrame:
    """Columns `<prefix>_full_<P>_<axis>`: a point set in full-frame pixels."""
    points = frame_points(frames, prefix, full_frame=True).reshape(-1, 6)
    return pd.DataFrame(points, columns=points_columns(f"{prefix}_full"), index=frames.index)


def with_full_frame_columns(frames: pd.DataFrame) -> pd.DataFrame:
    """The table with every point set also in full-frame pixels, as a run writes it."""
    return pd.concat([frames] + [full_frame_columns(frames, prefix) for prefix in PREFIXES], axis=1)
