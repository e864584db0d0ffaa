"""The short table printed at the end of a run."""

from __future__ import annotations

from typing import Any

from benchbench.records.headline import HEADLINE_METRICS
from benchbench.records.record import RunRecord


def format_summary(record: RunRecord) -> str:
    """A few lines: the run's axes, status, and its main metrics where present."""
    axes = " ".join(f"{k}={v}" for k, v in record.axes.items())
    status = f"skipped ({record.skip_reason})" if record.skipped else record.status
    lines = [f"run {record.key or '?'}: {axes}", f"  status: {status}"]
    if record.error:
        lines.append(f"  error: {record.error}")
    lines.extend(f"  warning: {warning}" for warning in record.warnings or [])
    metrics = record.metrics
    shown = [(name, metrics[name]) for name in HEADLINE_METRICS if name in metrics]
    width = max((len(name) for name, _ in shown), default=0)
    lines.extend(f"  {name:<{width}}  {_fmt(value)}" for name, value in shown)
    lines.extend(sequence_lines(metrics))
    if record.status == "ok" and record.config.get("limit") and record.config.get("speed", {}).get("enabled") is None:
        lines.append("  speed: not measured in a run with limit= (speed.enabled=true measures it)")
    if record.artifacts.get("record"):
        lines.append(f"  record: {record.artifacts['record']}")
    if record.kept_ok_record:
        lines.append(f"  kept the ok record of this key: {record.kept_ok_record}")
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
