"""Tab. 5 of the paper from run records: complexity and speed per detector and backend, and precision changes.

Both functions take the records DataFrame of `benchbench.records.table.load_records` (axes as columns,
config options as cfg.<axis>.<option>, metrics by their record names).
"""

from __future__ import annotations

import pandas as pd

from benchbench.records.table import RECORD
from benchbench.report.cells import MISSING
from benchbench.report.blocks import is_data_key
from benchbench.report.grouping import RECORDS, aggregate, config_columns, honest_by, row_statuses, row_values

FPS_METRICS: dict[str, str] = {
    "throughput": "throughput_fps.b16",
    "latency": "latency_ms.p50",
    "pipeline": "pipeline_fps",
}
"""What a Tab. 5 FPS cell shows: batch-16 throughput (the paper's batch), 1000 / batch-1 median
latency, or the end-to-end pipeline rate."""

SIZE_METRICS: tuple[str, ...] = ("params", "macs", "flops", "macs.paper_counter")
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
            labels[index] += "".join(f" {c.removeprefix('cfg.backend.')}={option_text(rows.at[index, c])}" for c in varying)
    return labels


def option_text(value: object) -> str:
    """An option's value as written in a config: 2, not the 2.0 a column of numbers and gaps holds."""
    return str(int(value)) if isinstance(value, float) and value.is_integer() else str(value)


def fps_values(frame: pd.DataFrame, fps: str) -> pd.Series:
    """The frames per second a record shows in Tab. 5 under the chosen FPS metric."""
    if fps not in FPS_METRICS:
        raise ValueError(f"fps {fps!r} is not one of {', '.join(FPS_METRICS)}")
    values = pd.to_numeric(_column(frame, FPS_METRICS[fps]), errors="coerce")
    return 1000.0 / values if fps == "latency" else values


def networked(frame: pd.DataFrame) -> pd.Series:
    """Per record: True where its detector is a network (some ok record of it counts parameters)."""
    ok = frame[frame["status"] == "ok"]
    with_params = set(ok.loc[pd.to_numeric(_column(ok, "params"), errors="coerce").notna(), "detector"])
    return frame["detector"].isin(with_params)


def backend_and_precision(frame: pd.DataFrame) -> pd.DataFrame:
    """The backend and precision (with its options) of each record; MISSING for a detector without a network."""
    variant = backend_variant(frame)
    backend = frame["backend"].astype(str)
    precision = pd.Series([v.removeprefix(b).strip() for v, b in zip(variant, backend)], index=frame.index)
    net = networked(frame)
    return pd.DataFrame({"backend": backend.where(net, MISSING), "precision": precision.where(net, MISSING)})


def tab5(frame: pd.DataFrame, fps: str = "throughput", include_all: bool = False,
         records: bool = False) -> pd.DataFrame:
    """Rows detector × backend × precision: n, params, true MACs and FLOPs, the paper counter's MACs, and FPS.

    Only ok runs unless include_all (then with a status column); a detector without a network has
    MISSING as backend and precision, and no sizes. With `records`, a column RECORDS lists
    each row's record files.
    """
    if frame.empty:
        raise ValueError("no records found")
    data = frame if include_all else frame[frame["status"] == "ok"]
    if data.empty:
        raise ValueError(f"no ok records among {len(frame)} (use --all to show failed and unavailable runs)")
    speed = f"fps.{fps}"
    data = data.assign(**backend_and_precision(data), **{speed: fps_values(data, fps)})
    # backend options are in the precision label; these others change a network's size or speed, and the
    # data and the tracker (a run's end-to-end rate depends on them) keep other runs in rows of their own
    options = [c for c in data.columns if c.startswith(("cfg.detector.", "cfg.speed.")) or c == "cfg.batch_size"]
    options += [c for c in ("dataset", "corruption", "tracker", *config_columns(data))
                if c in data.columns and (is_data_key(c) or c == "tracker")]
    keys = honest_by(data, ["detector", "backend", "precision"], options)
    data = data.assign(**{m: float("nan") for m in SIZE_METRICS if m not in data.columns})
    table = aggregate(data, keys, [*SIZE_METRICS, speed])
    if include_all:
        table.insert(0, "status", row_statuses(data, keys))
    if records:
        table[RECORDS] = row_values(data, keys, RECORD)
    table.index.names = [c.removeprefix("cfg.") for c in keys]
    return table


def precision_changes(frame: pd.DataFrame, metrics: tuple[str, ...] = ACCURACY_METRICS,
                      reference: str = "pytorch fp32", records: bool = False) -> pd.DataFrame:
    """Accuracy of every backend variant and its change against the `reference` variant's run on the same data.

    Runs are matched on detector, dataset (with its options), corruption (with severity), RoI and
    tracker; a run without a matching reference (and a detector without a network) shows no change.
    With `records`, a column RECORDS lists each row's record files (not the reference's).
    """
    data = frame[frame["status"] == "ok"]
    if data.empty:
        raise ValueError("no ok records found")
    parts = backend_and_precision(data)
    variant = (parts["backend"] + " " + parts["precision"]).where(parts["backend"] != MISSING, MISSING)
    data = data.assign(variant=variant)
    same = [c for c in data.columns if c in ("dataset", "corruption", "roi", "tracker")
            or c.startswith(("cfg.dataset.", "cfg.corruption.", "cfg.roi.", "cfg.tracker.", "cfg.detector."))
            or c == "cfg.limit"]
    present = [m for m in metrics if m in data.columns]
    if not present:
        raise ValueError(f"records have none of the accuracy metrics {', '.join(metrics)}")
    shown = [c for c in ("detector", "variant", "dataset", "corruption", "tracker") if c in data.columns]
    keys = honest_by(data, shown, same)
    flat = aggregate(data, keys, present)
    if records:
        flat[RECORDS] = row_values(data, keys, RECORD)
    flat = flat.reset_index()
    others = [k for k in keys if k != "variant"]
    base = flat.loc[flat["variant"] == reference, others + present]
    joined = flat.merge(base, on=others, how="left", suffixes=("", ".ref"))
    for metric in present:
        joined[f"Δ {metric}"] = joined[metric] - joined[f"{metric}.ref"]
    table = joined.drop(columns=[f"{m}.ref" for m in present]).set_index(keys)
    table.index.names = [c.removeprefix("cfg.") for c in keys]
    return table
