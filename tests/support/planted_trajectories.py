"""Planted point trajectories for the tracker and sequence-metric tests: truth plus detector-like faults.

The true trajectory is hunting-like: the rail moves laterally in the image (camera on the bogie)
with a sinusoid and a slow drift, the wheel point follows it with the lateral displacement D,
itself a sinusoid. The detection adds per-coordinate jitter, isolated outliers of one point and
bursts in which the wheel and rail points are lost (occlusion by vegetation). `detector_faults`
plants the same faults on any true trajectory (e.g. a synthetic sequence's ground truth).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from benchbench.core.camera import FPS, MM_PER_PX
from benchbench.core.frames import points_to_columns


@dataclass
class Planted:
    """A planted sequence: truth, detection (both (N, 3, 2) px), times and corner-case labels."""

    truth: np.ndarray
    detection: np.ndarray
    times: np.ndarray
    corner_case: list[str]
    mm_per_px: float = MM_PER_PX
    fps: float = FPS


def true_trajectory(n: int, rng: np.random.Generator, fps: float = FPS) -> np.ndarray:
    """(n, 3, 2) px: rail head 90 px wide moving by a hunting sinusoid and drift; D a sinusoid of ±5 mm."""
    t = np.arange(n) / fps
    phase = rng.uniform(0, 2 * np.pi, 2)
    rail_x = 80.0 + 6.0 * np.sin(2 * np.pi * 0.8 * t + phase[0]) + 4.0 * t / max(t[-1], 1.0)
    d_px = (5.0 / MM_PER_PX) * np.sin(2 * np.pi * 1.0 * t + phase[1]) + 20.0
    points = np.empty((n, 3, 2))
    points[:, 0, 0] = rail_x + d_px
    points[:, 1, 0] = rail_x
    points[:, 2, 0] = rail_x + 90.0
    points[:, 0, 1] = 120.0 + 0.5 * np.sin(2 * np.pi * 3.0 * t)
    points[:, 1, 1] = 128.0
    points[:, 2, 1] = 128.0
    return points


def detector_faults(
    truth: np.ndarray,
    corner_case: list[str],
    rng: np.random.Generator,
    jitter_px: float = 0.8,
    outlier_rate: float = 0.03,
    corner_loss: float = 1.0,
) -> np.ndarray:
    """Detections of a true (N, 3, 2) trajectory: jitter, isolated one-coordinate outliers, and inside
    corner cases (a share `corner_loss` of their frames) P_w and P_r1 lost together, as under vegetation."""
    n = len(truth)
    detection = truth + rng.normal(0.0, jitter_px, truth.shape)
    for k in np.flatnonzero(rng.random(n) < outlier_rate):
        point, axis = rng.integers(0, 3), rng.integers(0, 2)
        detection[k, point, axis] += rng.choice([-1, 1]) * rng.uniform(8.0, 40.0)
    lost = np.flatnonzero((np.asarray(corner_case) != "") & (rng.random(n) < corner_loss))
    offsets = rng.uniform(10.0, 40.0, len(lost)) * rng.choice([-1, 1], len(lost))
    detection[lost, :2, :] += offsets[:, None, None] + rng.normal(0.0, 4.0, (len(lost), 2, 2))
    return detection


def plant(
    n: int = 900,
    seed: int = 0,
    jitter_px: float = 0.8,
    outlier_rate: float = 0.03,
    bursts: int = 3,
    burst_frames: int = 8,
) -> Planted:
    """A planted sequence of n frames with jitter, isolated outliers and occlusion bursts."""
    rng = np.random.default_rng(seed)
    truth = true_trajectory(n, rng)
    corner = [""] * n
    for start in rng.choice(np.arange(30, n - burst_frames, 2 * burst_frames), size=bursts, replace=False):
        corner[start : start + burst_frames] = ["vegetation"] * burst_frames
    detection = detector_faults(truth, corner, rng, jitter_px, outlier_rate)
    return Planted(truth=truth, detection=detection, times=np.arange(n) / FPS, corner_case=corner)


def track(tracker, planted: Planted) -> tuple[np.ndarray, list[str], list[tuple[str, ...]]]:
    """Run a tracker over a planted sequence: (N, 3, 2) points, verdicts and fired rules."""
    from benchbench.core.contracts import Calibration

    tracker.reset(Calibration(mm_per_px=planted.mm_per_px, fps=planted.fps))
    steps = [tracker.update(p.astype(np.float32), float(t)) for p, t in zip(planted.detection, planted.times)]
    return np.stack([s.points for s in steps]), [s.verdict for s in steps], [s.fired_rules for s in steps]


def frames_table(planted: Planted, tracker, sequence: str = "planted") -> pd.DataFrame:
    """The runner-shaped per-frame table of a tracker run over a planted sequence."""
    points, verdicts, fired = track(tracker, planted)
    rows = []
    for k in range(len(planted.times)):
        row = {
            "sequence": sequence,
            "frame": k,
            "time_s": planted.times[k],
            "fps": planted.fps,
            "mm_per_px": planted.mm_per_px,
            "corner_case": planted.corner_case[k],
        }
        row.update(points_to_columns("gt", planted.truth[k]))
        row.update(points_to_columns("raw", planted.detection[k]))
        row.update(points_to_columns("pred", points[k]))
        row["verdict"] = verdicts[k]
        row["fired_rules"] = ";".join(fired[k])
        rows.append(row)
    return pd.DataFrame(rows)
