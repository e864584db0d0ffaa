"""The headline metrics: those a run prints at its end and the report shows by default."""

HEADLINE_METRICS: tuple[str, ...] = (
    "bin_0_1.P_w",
    "bin_0_1.P_r1",
    "bin_0_1.mean3",
    "bin_gt_20.mean3",
    "err_px_mean.mean3",
    "miss_nan_rate",  # NaN points, counted as misses in bin_gt_20
    "n_nan_points",
    "implausible_rate",
    "disp_rmse_mm",
    "disp_rmse_mm.raw",
    "disp_drmse_mm",
    "disp_drmse_mm.raw",
    "disp_gain.raw",
    "disp_gain.raw.ci",
    "roi_hit_rate",
    "params",
    "macs",
    "latency_ms.p50",
    "pipeline_fps",
)
