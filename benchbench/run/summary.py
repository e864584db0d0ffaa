"""The short table printed at the end of a run."""

from __future__ import annotations

from typing import Any

HEADLINE_METRICS: tuple[str, ...] = (
    # the metrics a run prints at its end and the report shows by default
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


def format_summary(record: dict[str, Any]) -> str:
    """A few lines: the run's axes, status, and its main metrics where present."""
    axes = " ".join(f"{k}={v}" for k, v in record.get("axes", {}).items())
    reason = record.get("skip_reason", "ok record exists; force=true reruns")
    status = f"skipped ({reason})" if record.get("skipped") else record.get("status", "?")
    lines = [f"run {record.get('key', '?')}: {axes}", f"  status: {status}"]
    if record.get("error"):
        lines.append(f"  error: {record['error']}")
    lines.extend(f"  warning: {warning}" for warning in record.get("warnings", []))
    metrics = record.get("metrics", {})
    shown = [(name, metrics[name]) for name in HEADLINE_METRICS if name in metrics]
    width = max((len(name) for name, _ in shown), default=0)
    lines.extend(f"  {name:<{width}}  {_fmt(value)}" for name, value in shown)
    lines.extend(sequence_lines(metrics))
    config = record.get("config", {})
    if record.get("status") == "ok" and config.get("limit") and config.get("speed", {}).get("enabled") is None:
        lines.append("  speed: not measured in a run with limit= (speed.enabled=true measures it)")
    if record.get("artifacts", {}).get("record"):
        lines.append(f"  record: {record['artifacts']['record']}")
    if record.get("kept_ok_record"):
        lines.append(f"  kept the ok record of this key: {record['kept_ok_record']}")
    return "\n".join(lines)


def sequence_lines(metrics: dict[str, Any]) -> list[str]:
    """One line per sequence of a sequence run: its ΔD error, tracked and raw, and its raw gain with the 95% interval."""
    names = sorted(key.split("@", 1)[1] for key in metrics if key.startswith("n_frames@"))
    width = max((len(name) for name in names), default=0)
    return [
        f"  @{name:<{width}}  disp_drmse_mm {_fmt(metrics.get(f'disp_drmse_mm@{name}', float('nan')))}"
        f"  .raw {_fmt(metrics.get(f'disp_drmse_mm.raw@{name}', float('nan')))}"
        f"  disp_gain.raw {_fmt(metrics.get(f'disp_gain.raw@{name}', float('nan')))}"
        f" ± {_fmt(metrics.get(f'disp_gain.raw.ci@{name}', float('nan')))}"
        for name in names
    ]


def _fmt(value: float) -> str:
    """Shares as percentages-looking decimals, counts in SI units."""
    if value is None or value != value:
        return "n/a"
    if abs(value) >= 1e6:
        return f"{value / 1e9:.3f} G" if abs(value) >= 1e9 else f"{value / 1e6:.3f} M"
    return f"{value:.4g}"
