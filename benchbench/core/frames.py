"""The per-frame predictions table of a run: one row per frame, points as flat columns.

Columns: sequence, frame, time_s, fps, mm_per_px, corner_case, group, source, roi_x, roi_y, roi_w, roi_h
(the RoI box in the full frame; all 0 where the image was not cropped), then for each
prefix in PREFIXES and each point `<prefix>_<P>_x`, `<prefix>_<P>_y`; verdict, fired_rules (";"-joined).
gt/raw/pred points are in RoI-crop pixels (what the detector saw); add roi_x/roi_y for full-frame
pixels (see `frame_points(..., full_frame=True)`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchbench.core.keypoints import POINT_NAMES

PREFIXES: tuple[str, ...] = ("gt", "raw", "pred")
"""gt: ground truth; raw: the detector's points; pred: the tracker's points."""


def points_columns(prefix: str) -> list[str]:
    """The six column names of one point set, in (P_w x, y, P_r1 x, y, P_r2 x, y) order."""
    return [f"{prefix}_{name}_{axis}" for name in POINT_NAMES for axis in ("x", "y")]


def points_to_columns(prefix: str, points: np.ndarray | None) -> dict[str, float]:
    """One frame's (3, 2) points (or None: NaN) as a dict of its six columns."""
    values = np.full(6, np.nan) if points is None else np.asarray(points, dtype=np.float64).reshape(6)
    return dict(zip(points_columns(prefix), values.tolist()))


def frame_points(frames: pd.DataFrame, prefix: str, full_frame: bool = False) -> np.ndarray:
    """The (N, 3, 2) float64 points of one prefix; in full-frame pixels if asked (adds roi_x/roi_y)."""
    points = frames[points_columns(prefix)].to_numpy(dtype=np.float64).reshape(-1, 3, 2)
    if full_frame:
        offset = frames[["roi_x", "roi_y"]].to_numpy(dtype=np.float64).reshape(-1, 1, 2)
        points = points + offset
    return points


def full_frame_columns(frames: pd.DataFrame, prefix: str) -> pd.DataFrame:
    """Columns `<prefix>_full_<P>_<axis>`: a point set in full-frame pixels."""
    points = frame_points(frames, prefix, full_frame=True).reshape(-1, 6)
    return pd.DataFrame(points, columns=points_columns(f"{prefix}_full"), index=frames.index)
