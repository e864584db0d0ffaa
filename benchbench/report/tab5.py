"""Tab. 5 of the paper from run records: complexity and speed per detector and backend, and precision changes.

Both functions take the records DataFrame of `benchbench.report.tables.load_records` (axes as columns,
config options as cfg.<axis>.<option>, metrics by their DESIGN.md names).
"""

from __future__ import annotations

import pandas as pd

FPS_METRICS: dict[str, str] = {
    "throughput": "throughput_fps.b16",
    "latency": "latency_ms.p50",
    "pipeline": "pipeline_fps",
}
"""What a Tab. 5 FPS cell shows: batch-16 throughput (the paper's batch), 1000 / batch-1 median
latency, or the end-to-end pipeline rate."""

UNAVAILABLE = "unavailable"
ACCURACY_METRICS: tuple[str, ...] = ("bin_0_1.mean3", "bin_0_1.P_w", "bin_0_1.P_r1", "err_px_mean.mean3")


def _column(frame: pd.DataFrame, name: str) -> pd.Series:
    """A column by name, or NaN where no record has it."""
    return frame[name] if name in frame.columns else pd.Series(float("nan"), index=frame.index)


def backend_variant(frame: pd.DataFrame) -> pd.Series:
    """'pytorch fp32', 'pytorch bf16 channels_last', 'onnxruntime int8 int8.method=percentile', ... per record.

    Backend options that differ between records of one backend and precision are named in the
    label, so that runs of different settings are never averaged together.
    """
    precision = _column(frame, "cfg.backend.precision").fillna("").astype(str)
    nhwc = _column(frame, "cfg.backend.channels_last").map(lambda v: " channels_last" if v is True else "")
    base = (frame["backend"].astype(str) + " " + precision).str.strip() + nhwc
    fixed = {"cfg.backend.name", "cfg.backend.precision", "cfg.backend.channels_last"}
    options = [c for c in frame.columns if c.startswith("cfg.backend.") and c not in fixed]
    labels = base.copy()
    for _, rows in frame.groupby(base, sort=False):
        varying = [c for c in options if rows[c].astype(object).map(repr).nunique() > 1]
        for index in rows.index:
            labels[index] += "".join(f" {c.removeprefix('cfg.backend.')}={rows.at[index, c]}" for c in varying)
    return labels


def fps_values(frame: pd.DataFrame, fps: str) -> pd.Series:
    """The frames per second a record shows in Tab. 5 under the chosen FPS metric."""
    if fps not in FPS_METRICS:
        raise ValueError(f"fps {fps!r} is not one of {', '.join(FPS_METRICS)}")
    values = pd.to_numeric(_column(frame, FPS_METRICS[fps]), errors="coerce")
    return 1000.0 / values if fps == "latency" else values


def tab5(frame: pd.DataFrame, fps: str = "throughput") -> pd.DataFrame:
    """Rows detectors; params (M), true MACs and FLOPs (G), the paper counter's MACs (G), FPS per backend variant.

    Records of one detector and variant are averaged; a variant whose runs were all unavailable
    shows 'unavailable'; a detector without a network (the classical baseline) has no MACs.
    """
    if frame.empty:
        raise ValueError("no records found")
    data = frame.assign(variant=backend_variant(frame), fps=fps_values(frame, fps))
    ok = data[data["status"] == "ok"]
    sizes = pd.DataFrame(index=pd.Index(sorted(data["detector"].unique()), name="detector"))
    for column, metric, unit in (("params (M)", "params", 1e6), ("MACs (G)", "macs", 1e9),
                                 ("FLOPs (G)", "flops", 1e9), ("Tab. 5 counter (G)", "macs.paper_counter", 1e9)):
        values = pd.to_numeric(_column(ok, metric), errors="coerce") / unit
        sizes[column] = values.groupby(ok["detector"]).mean()
    speeds = ok.pivot_table(index="detector", columns="variant", values="fps", aggfunc="mean")
    unavailable = data[data["status"] == "unavailable"].groupby(["detector", "variant"]).size()
    table = sizes.join(speeds.rename(columns=lambda v: f"FPS {v}"), how="left").astype(object)
    for (detector, variant), _ in unavailable.items():
        column = f"FPS {variant}"
        if column not in table.columns:
            table[column] = pd.Series(float("nan"), index=table.index, dtype=object)
        if pd.isna(table.at[detector, column]):
            table.at[detector, column] = UNAVAILABLE
    return table


def precision_changes(frame: pd.DataFrame, metrics: tuple[str, ...] = ACCURACY_METRICS,
                      reference: str = "pytorch fp32") -> pd.DataFrame:
    """Accuracy of every backend variant and its change against the `reference` variant's run on the same data.

    Runs are matched on detector, dataset (with its options), corruption (with severity), RoI and
    tracker; a run without a matching reference shows no change.
    """
    data = frame[frame["status"] == "ok"].assign(variant=lambda f: backend_variant(f))
    if data.empty:
        raise ValueError("no ok records found")
    same = [c for c in data.columns if c in ("detector", "dataset", "corruption", "roi", "tracker")
            or c.startswith(("cfg.dataset.", "cfg.corruption.", "cfg.roi.", "cfg.tracker.", "cfg.detector."))
            or c in ("cfg.seed", "cfg.limit")]
    present = [m for m in metrics if m in data.columns]
    if not present:
        raise ValueError(f"records have none of the accuracy metrics {', '.join(metrics)}")
    values = data[same + ["variant"] + present].copy()
    values[present] = values[present].apply(pd.to_numeric, errors="coerce")
    # missing options (None) must match each other, so they become a string too
    keyed = values.assign(**{c: values[c].astype(object).fillna("-").astype(str) for c in same})
    base = keyed[keyed["variant"] == reference].groupby(same)[present].mean()
    table = keyed.groupby(same + ["variant"])[present].mean()
    joined = table.join(base.add_prefix("ref."), on=same)
    for metric in present:
        joined[f"Δ {metric}"] = joined[metric] - joined[f"ref.{metric}"]
    table = joined.drop(columns=[f"ref.{m}" for m in present]).reset_index()
    keep = ["detector", "variant"] + [c for c in ("dataset", "corruption", "tracker") if c in table.columns]
    return table[keep + present + [f"Δ {m}" for m in present]].set_index(["detector", "variant"])
