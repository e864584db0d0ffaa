"""Drawn RoI sequences with exact points, and the runner-shaped table of a tracker run over them."""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchbench.core.contracts import Calibration
from benchbench.core.frames import points_to_columns
from support.drawn_rois import draw_roi

MM = 0.78
DRAWN_BANDS = {"wheel_band_px": [-42, 22, -80, -12]}
"""The drawn flange stands over the rail head's edge, so the wheel's band stops above the rail."""


def drawn_sequence(n: int, seed: int) -> tuple[list[np.ndarray], np.ndarray]:
    """n drawn RoIs (a new background each frame, as it runs past) and their (n, 3, 2) true points.

    The rail sways by ±1.5 px and the flange swings on it by ±2 px (±1.6 mm of D), in steps of a
    fraction of a pixel.
    """
    rng = np.random.default_rng(seed)
    images, points = [], []
    for i in range(n):
        image, truth = draw_roi(80 + 1.5 * np.sin(i / 15), 8 + 2.0 * np.sin(i / 10), 0.0, rng)
        images.append(image)
        points.append(truth)
    return images, np.stack(points).astype(np.float64)


def frames_table(images: list[np.ndarray], truth: np.ndarray, detection: np.ndarray, tracker) -> pd.DataFrame:
    """The runner-shaped table of a tracker run over drawn frames, the frames passed where it wants them."""
    tracker.reset(Calibration(mm_per_px=MM, fps=30.0))
    rows = []
    for k, (image, points) in enumerate(zip(images, detection)):
        frame = {"frame": image} if tracker.wants_frames else {}
        step = tracker.update(points.astype(np.float32), k / 30.0, **frame)
        row = {"sequence": "drawn", "frame": k, "time_s": k / 30.0, "fps": 30.0, "mm_per_px": MM, "corner_case": "",
               "verdict": step.verdict, "fired_rules": ";".join(step.fired_rules)}
        row.update(points_to_columns("gt", truth[k]))
        row.update(points_to_columns("raw", points))
        row.update(points_to_columns("pred", step.points))
        rows.append(row)
    return pd.DataFrame(rows)
