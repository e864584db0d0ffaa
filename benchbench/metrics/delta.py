"""ΔD metrics on arrays: the error of D's change within a sequence, and how precisely a sequence measures a gain.

The monitoring system's output is ΔD, the change of the displacement over time, so a constant
error of a sequence (its bias) does not reach it. `centred_rmse` is the RMSE left after removing
each sequence's mean error. `slope_half_width` says how far the least-squares gain of one
sequence can be trusted: a sequence whose D hardly moves, under frame noise, measures no gain.

Inputs are flat arrays of one or more sequences, with a label per row (`groups`); rows of a
sequence are in time order and contiguous where the time order matters (slope_half_width).
"""

from __future__ import annotations

import math

import numpy as np

Z_975 = 1.959963984540054
"""The standard normal's 97.5% quantile."""
GAIN_CI_MEASURED = 0.1
"""Half-width of a gain's 95% interval up to which a sequence measures a gain; wider, it moves too little for its
noise and its gain says nothing."""


def centred(values: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """(N,) float values less the mean of their group (groups: (N,) labels); every value must be finite."""
    values = np.asarray(values, dtype=np.float64)
    _, index = np.unique(groups, return_inverse=True)
    means = np.bincount(index, weights=values) / np.bincount(index)
    return values - means[index]


def centred_rmse(errors: np.ndarray, groups: np.ndarray) -> float:
    """RMSE of (N,) errors after removing each group's mean error (NaN entries left out); NaN if none is finite."""
    errors = np.asarray(errors, dtype=np.float64)
    finite = np.isfinite(errors)
    if not finite.any():
        return float("nan")
    return float(np.sqrt(np.mean(centred(errors[finite], np.asarray(groups)[finite]) ** 2)))


def lag1_autocorrelation(values: np.ndarray, groups: np.ndarray) -> float:
    """Lag-1 autocorrelation of (N,) values, pairing neighbours of one group only; 0 where it cannot be told."""
    groups = np.asarray(groups)
    values = centred(values, groups)
    same = groups[1:] == groups[:-1]
    denominator = float(np.sum(values**2))
    if not same.any() or denominator <= 0:
        return 0.0
    return float(np.sum(values[1:][same] * values[:-1][same]) / denominator)


def t_quantile_975(dof: float) -> float:
    """Student's t 97.5% quantile at `dof` degrees of freedom (Cornish–Fisher expansion; within 1% for dof ≥ 3)."""
    z = Z_975
    return (z + (z**3 + z) / (4 * dof) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * dof**2)
            + (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / (384 * dof**3))


def slope_half_width(truth: np.ndarray, found: np.ndarray, groups: np.ndarray) -> float:
    """Half-width of the 95% interval of the slope of (N,) `found` on (N,) `truth`, both centred per group.

    Rows of a group in time order. The residuals of a detector's D are correlated from frame to
    frame, and so is a smooth true motion, so the frames are fewer independent samples than they
    look: the slope's variance is inflated by (1 + ρ)/(1 − ρ), ρ the product of the lag-1
    autocorrelations of the true D and of the residuals (Bretherton et al. 1999), and the t
    quantile is taken at the effective degrees of freedom (at least 3). NaN without a swing or enough frames.
    """
    groups = np.asarray(groups)
    x, y = centred(truth, groups), centred(found, groups)
    swing = float(np.sum(x**2))
    n_groups = len(np.unique(groups))
    dof = len(x) - n_groups - 1
    if swing <= 1e-12 or dof < 1:
        return float("nan")
    residuals = y - (np.sum(x * y) / swing) * x
    variance = float(np.sum(residuals**2)) / dof / swing
    # only a positive product inflates: a negative one would claim more samples than frames
    rho = min(max(lag1_autocorrelation(x, groups) * lag1_autocorrelation(residuals, groups), 0.0), 0.99)
    inflation = (1 + rho) / (1 - rho)
    effective_dof = max(dof / inflation, 3.0)
    return float(t_quantile_975(effective_dof) * math.sqrt(variance * inflation))
