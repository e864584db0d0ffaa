"""Lateral (x) error bins and error statistics of point detections (Fig. 9, 13 of the paper).

The x-error is scored in pixels of the image the points belong to (the 256×256 crop), rounded
to whole pixels as the paper's labels are, which gives the bin edges of the authors'
evaluation: "0-1 px" is [0, 1.5), "1-5 px" [1.5, 5.5), "5-20 px" [5.5, 20.5), miss ≥ 20.5.
A point that was not predicted (a NaN coordinate) counts as a miss; `miss_nan_rate` says which
share of the points were such misses.
"""

from __future__ import annotations

import numpy as np

from benchbench.core.keypoints import POINT_NAMES

BIN_EDGES: tuple[float, float, float] = (1.5, 5.5, 20.5)
BIN_NAMES: tuple[str, str, str, str] = ("bin_0_1", "bin_1_5", "bin_5_20", "bin_gt_20")


def x_errors(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Absolute x-error in pixels, shape (N, 3), from (N, 3, 2) predictions and ground truth; a NaN point → inf."""
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    if pred.shape != gt.shape or pred.ndim != 3 or pred.shape[1:] != (3, 2):
        raise ValueError(f"predictions {pred.shape} and ground truth {gt.shape} must both be (N, 3, 2)")
    err = np.abs(pred[..., 0] - gt[..., 0])
    return np.where(np.isnan(err) | np.isnan(pred).any(axis=-1), np.inf, err)


def nan_points(points: np.ndarray) -> int:
    """How many of the (N, 3, 2) points have a NaN coordinate (points not found)."""
    return int(np.isnan(np.asarray(points, dtype=np.float64)).any(axis=-1).sum())


def bin_shares(errors: np.ndarray) -> dict[str, float]:
    """Share of errors in each bin (bin_0_1 … bin_gt_20), for a 1-D array of x-errors."""
    errors = np.asarray(errors, dtype=np.float64).ravel()
    if errors.size == 0:
        return {name: float("nan") for name in BIN_NAMES}
    index = np.searchsorted(np.asarray(BIN_EDGES), errors, side="right")
    counts = np.bincount(index, minlength=len(BIN_NAMES))
    return {name: float(c) / errors.size for name, c in zip(BIN_NAMES, counts)}


def point_metrics(pred: np.ndarray, gt: np.ndarray, mm_per_px: np.ndarray | float) -> dict[str, float]:
    """Bins per point and for mean3, and x-error statistics in px and mm, as flat metric names.

    mean3 bins pool the three points' errors (the share of all point detections in each bin,
    which is the mean of the three per-point shares).
    """
    errors = x_errors(pred, gt)
    scale = np.broadcast_to(np.asarray(mm_per_px, dtype=np.float64).reshape(-1, 1), errors.shape)
    metrics: dict[str, float] = {}
    columns = [(name, errors[:, k], scale[:, k]) for k, name in enumerate(POINT_NAMES)]
    columns.append(("mean3", errors.ravel(), scale.ravel()))
    for label, err, mm in columns:
        for bin_name, share in bin_shares(err).items():
            metrics[f"{bin_name}.{label}"] = share
        finite = np.isfinite(err)
        metrics[f"err_px_mean.{label}"] = float(np.mean(err[finite])) if finite.any() else float("nan")
        metrics[f"err_px_median.{label}"] = float(np.median(err[finite])) if finite.any() else float("nan")
        metrics[f"err_mm_mean.{label}"] = float(np.mean(err[finite] * mm[finite])) if finite.any() else float("nan")
    metrics["n_samples"] = float(errors.shape[0])
    metrics["miss_nan_rate"] = nan_points(pred) / errors.size if errors.size else float("nan")
    return metrics
