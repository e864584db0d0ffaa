"""Displacement metrics of stills: how well D = (x_w − x_r1)·mm_per_px is measured without time.

Input is the runner's per-frame table (benchbench.core.frames) of labelled stills.

- disp_rmse_mm, disp_max_mm, disp_bias_mm (and `.raw`): the error of D in mm over the stills.
- disp_gain (and `.raw`): the least-squares slope of the detected D on the true D. Stills of a
  swing set (same `group`: one scene, only the wheel moved) are centred on their group, so the
  gain says how much of the wheel's own motion the detector follows; ungrouped stills are centred
  on their common mean, so the gain also reflects how D varies between scenes.
- disp_drmse_mm (and `.raw`), swing sets only: the RMSE of D's error after removing each set's
  mean error, the stills' counterpart of a sequence's ΔD error.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from benchbench.metrics.delta import centred_rmse
from benchbench.metrics.sequence import displacement_gain, displacements, error_bias, error_stats, text_column

POOLED = "*"
"""Group name of the stills that belong to no swing set: they are centred together."""


def stills_metrics(frames: pd.DataFrame) -> dict[str, float]:
    """disp_rmse_mm, disp_max_mm, disp_bias_mm, disp_gain and, of swing sets, disp_drmse_mm (tracked and `.raw`) of labelled stills."""
    d = displacements(frames)
    groups = text_column(frames, "group")
    in_set = groups != ""
    evaluation = d.assign(group=np.where(in_set, groups, POOLED))
    metrics: dict[str, float] = {}
    for column, suffix in (("D_pred_mm", ""), ("D_raw_mm", ".raw")):
        errors = (evaluation[column] - evaluation["D_gt_mm"]).to_numpy(dtype=np.float64)
        metrics.update(error_stats(errors, suffix))
        metrics.update(error_bias(errors, suffix))
        metrics.update(displacement_gain(evaluation, column, suffix, by="group"))
        if in_set.any():
            metrics[f"disp_drmse_mm{suffix}"] = centred_rmse(errors[in_set], groups[in_set])
    return metrics
