"""python -m benchbench.report --paper RESULTS_DIR: every table and figure of the paper from existing records.

Reads every `records` folder under the given folders and writes into one folder the Fig. 9 and
Fig. 13 error bins (clean and corruption=mixed test stills, tables and figures), Tab. 4, Tab. 5 and
the precision table, plus `paper.md`: each headline number beside the paper's published value.
Nothing is run; a table without records is named in paper.md instead.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd
from tqdm import tqdm

from benchbench.metrics.delta import GAIN_CI_MEASURED
from benchbench.records.table import load_records
from benchbench.report.blocks import is_data_key
from benchbench.report.cells import MISSING, key_text
from benchbench.report.columns import VARIANT
from benchbench.report.grouping import config_columns, hashable
from benchbench.report.tab5 import FPS_METRICS, precision_changes, tab5
from benchbench.report.figures import bin_columns, write_bins_figures
from benchbench.report.table_files import write_tables
from benchbench.report.tables import make_table, tab4

PAPER_VALUES: dict[str, dict[str, Any]] = {
    "fig9.lightpointnet.bin_0_1.P_w": {"value": "≈ 70%", "where": "Fig. 9"},
    "fig13.lightpointnet.bin_0_1.P_w": {"value": "≈ 23–30%", "where": "Fig. 13"},
    "fig13ab.lightpointnet_clean.clean": {"value": "≈ 70%", "where": "Fig. 9"},
    "fig13ab.lightpointnet_clean.mixed": {"value": "23.2%", "where": "Fig. 13 (a)"},
    "fig13ab.lightpointnet.mixed": {"value": "29.7% (+6.5)", "where": "Fig. 13 (b)"},
    "tab5.lightpointnet.params": {"value": "2.86 M", "where": "Tab. 5"},
    "tab5.lightpointnet.macs.paper_counter": {"value": "5.51 G", "where": "Tab. 5 (FLOPs)"},
    "tab5.poseresnet.macs.paper_counter": {"value": "12.90 G", "where": "Tab. 5 (FLOPs)"},
    "tab5.lightpointnet.pytorch.pipeline_fps": {"value": "20 FPS", "where": "Tab. 5 (PyTorch)"},
    "tab5.lightpointnet.tensorrt int8.pipeline_fps": {"value": "39 FPS", "where": "Tab. 5 (TensorRT int8, embedded GPU)"},
}
"""Published values of Shi et al. that the measured headline numbers are set beside in paper.md.

Fig. 9: about 70% of LightPointNet's P_w x-errors lie in 0–1 px on the clean test set; Fig. 13:
about 23–30% under the corrupted set; Tab. 5: LightPointNet has 2.86 M parameters, the FLOPs
column prints 5.51 G (LightPointNet) and 12.90 G (PoseResNet), and the pipeline runs at 39 FPS
with TensorRT int8 on an embedded GPU (20 FPS in PyTorch). Tab. 4 and the precision table have
no value here: paper.md shows '–' for them.
"""

FIG13_TRAININGS: tuple[tuple[str, str], ...] = (("(a) trained clean", "lightpointnet_clean"),
                                                ("(b) trained with corruptions", "lightpointnet"))
"""Fig. 13's two trainings of LightPointNet: the detector of each (python -m benchbench -m experiment=fig13ab)."""

BIN_POINTS: tuple[str, ...] = ("P_w", "mean3")
"""The points whose x-error bins the Fig. 9 / 13 tables show (the figures add P_r1)."""


def records_folders(roots: list[Path]) -> list[Path]:
    """Every folder named `records` under the roots (a root that is one counts); sorted."""
    found: set[Path] = set()
    for root in roots:
        if not root.is_dir():
            raise FileNotFoundError(f"{root}: no such folder of results")
        if root.name == "records":
            found.add(root)
        found.update(p for p in root.rglob("records") if p.is_dir())
    return sorted(found)


def stills(frame: pd.DataFrame, corruption: str) -> pd.DataFrame:
    """The records of the test stills under one corruption (none: Fig. 9, mixed: Fig. 13).

    Swing sets are other data; where some records read the whole split, those of a `limit` (the speed
    runs of Tab. 5 read the first 64 stills) are left out, so that every row shares its samples.
    """
    if frame.empty or "dataset" not in frame.columns:
        return frame.iloc[0:0]
    chosen = frame[(frame["dataset"] == "synthetic_stills") & (frame["corruption"] == corruption)]
    if "cfg.dataset.swing_shifts" in chosen.columns:
        chosen = chosen[chosen["cfg.dataset.swing_shifts"].fillna(0) == 0]
    if "cfg.limit" in chosen.columns and chosen["cfg.limit"].isna().any():
        chosen = chosen[chosen["cfg.limit"].isna()]
    return chosen


TAB4_RAW: tuple[str, ...] = ("n_frames", "implausible_rate", *(f"implausible_rate.rule{k}" for k in range(1, 6)))
"""Tab. 4's columns of the detections themselves, the same under every tracker."""
TAB4_TRACKED = "disp_rmse_mm"
"""Tab. 4's column of the tracked result, one per tracker."""


def pipeline_name(detector: str, refiner: str = "none") -> str:
    """A pipeline as one name: the detector, with its refiner after a + where it has one (lightpointnet_skip+patch)."""
    return "+".join(v for v in (detector, refiner) if v != "none")


def by_pipeline(table: pd.DataFrame) -> pd.DataFrame:
    """The table with its detector and refiner row keys as one `pipeline` key in their place (narrower in print)."""
    names = list(table.index.names)
    if "detector" not in names or "refiner" not in names:
        return table
    flat = table.reset_index()
    flat.insert(names.index("detector"), "pipeline", [pipeline_name(d, r) for d, r in zip(flat["detector"], flat["refiner"])])
    keys = [n for n in names if n != "refiner"]
    keys[keys.index("detector")] = "pipeline"
    return flat.drop(columns=["detector", "refiner"]).set_index(keys)


def tracker_order(tracker: str) -> tuple[bool, str]:
    """Sort key of Tab. 4's trackers: none first (the detector's own points), then by name."""
    return tracker != "none", tracker


TAB4_DELTA: tuple[str, ...] = ("disp_drmse_mm", "disp_bias_mm", "disp_gain", "disp_gain.ci", "disp_jitter_mm")
"""Tab. 4's lead, the system's output: the ΔD error, the bias it leaves out, the gain with its interval, the jitter."""


def paper_tab4_delta(table: pd.DataFrame) -> pd.DataFrame:
    """Tab. 4's lead: ΔD per sequence, detector and tracker (tracker none, the detector's own points, first)."""
    keys = [n for n in table.index.names if n != "tracker"] + ["tracker"]
    flat = table.reset_index()
    flat = flat.assign(order=flat["tracker"].map(tracker_order)).sort_values([*keys[:-1], "order"], kind="stable")
    table = flat.set_index(keys)[[c for c in TAB4_DELTA if c in flat.columns]]
    if "disp_gain.ci" in table.columns:
        interval = table["disp_gain.ci"]
        measured = pd.Series(np.where(interval <= GAIN_CI_MEASURED, "yes", "no"), index=table.index, dtype=object)
        measured[interval.isna()] = None
        table.insert(table.columns.get_loc("disp_gain.ci") + 1, "gain_measured", measured)
    return table


def paper_tab4(table: pd.DataFrame) -> pd.DataFrame:
    """Tab. 4 as a paper sets it: per sequence and detector the frames and implausible shares, and the D RMSE
    under each tracker side by side (tracker none first: the detector's own points)."""
    keys = [n for n in table.index.names if n != "tracker"]
    flat = table.reset_index()
    raw = flat.drop_duplicates(keys).set_index(keys)[[c for c in TAB4_RAW if c in flat.columns]]
    trackers = sorted(flat["tracker"].unique(), key=tracker_order)
    tracked = flat.set_index([*keys, "tracker"])[TAB4_TRACKED].unstack("tracker")[trackers]
    tracked.columns = [f"{TAB4_TRACKED}{VARIANT}{t}" for t in trackers]
    return raw.join(tracked)


def speed_runs(frame: pd.DataFrame) -> pd.DataFrame:
    """The records behind Tab. 5: those that measured batch throughput or latency, on the one data (dataset,
    corruption, their options, limit) that the most detector and backend variants ran on."""
    columns = [c for c in (FPS_METRICS["throughput"], FPS_METRICS["latency"]) if c in frame.columns]
    if not columns:
        return frame.iloc[0:0]
    measured = frame[frame[columns].notna().any(axis=1)]
    data = [c for c in ("dataset", "corruption", *config_columns(measured)) if c in measured.columns and is_data_key(c)]
    variants = [c for c in ("detector", "backend", "cfg.backend.precision") if c in measured.columns]
    if not data or measured.empty:
        return measured
    labels = measured[data].astype(object).apply(lambda row: repr(tuple(row)), axis=1)
    sizes = hashable(measured, variants)[variants].assign(block=labels).drop_duplicates().groupby("block").size()
    return measured[labels == sizes.idxmax()]


def _row_label(index: Any, names: list[str]) -> str:
    """A table row's keys as 'name=value, ...', leaving out empty and missing values."""
    values = index if isinstance(index, tuple) else (index,)
    return ", ".join(f"{n}={key_text(v)}" for n, v in zip(names, values) if key_text(v) not in ("", MISSING))


def _percent(value: Any) -> str:
    return MISSING if pd.isna(value) else f"{100 * float(value):.1f}%"


def _scaled(unit: str, scale: float, decimals: int = 2) -> Callable[[Any], str]:
    return lambda v: MISSING if pd.isna(v) else f"{float(v) / scale:.{decimals}f} {unit}"


def _paper(key: str) -> tuple[str, str]:
    """The paper's value and where it is printed, or '–' twice."""
    entry = PAPER_VALUES.get(key)
    return (f"{entry['value']} (paper)", entry["where"]) if entry else (MISSING, MISSING)


class Summary:
    """paper.md as it is built: one section per table, a headline table of measured beside paper values."""

    def __init__(self, folders: list[Path]) -> None:
        self.lines = ["# The paper's tables and figures from benchbench records", "",
                      "Records read from: " + (", ".join(f"`{f}`" for f in folders) or "none"), "",
                      "Values marked (paper) are those Shi et al. publish; '–' where the paper gives none.", ""]

    def section(self, title: str, written: list[Path], note: str | None = None) -> None:
        self.lines += [f"## {title}", ""]
        if note:
            self.lines += [note, ""]
        if written:
            self.lines += ["Files: " + ", ".join(f"`{p.name}`" for p in written), ""]

    def headlines(self, rows: list[tuple[str, str, str, str]]) -> None:
        """Rows of (quantity, row, measured, paper key)."""
        if not rows:
            return
        self.lines += ["| quantity | row | measured | paper | where in the paper |", "|:--|:--|--:|--:|:--|"]
        for quantity, row, measured, key in rows:
            paper, where = _paper(key)
            self.lines.append(f"| {quantity} | {row} | {measured} | {paper} | {where} |")
        self.lines.append("")

    def text(self) -> str:
        return "\n".join(self.lines).rstrip() + "\n"


def _bins(summary: Summary, frame: pd.DataFrame, figure: str, corruption: str, out: Path, figures: bool) -> None:
    title = f"{figure}: x-error bins on test stills, corruption={corruption}"
    data = stills(frame, corruption)
    stem = figure.lower().replace(". ", "")
    metrics = [column for point in BIN_POINTS for column in bin_columns(point)]
    try:
        table = make_table(data, None, metrics)
    except (ValueError, KeyError) as exc:
        summary.section(title, [], f"no records for {figure} ({exc})")
        return
    written = write_tables(table, out, f"{stem}_bins", caption=f"{figure}: share of x-errors in each bin on the "
                           "synthetic test stills.")
    if figures:
        written += write_bins_figures(data, None, out / f"{stem}_bins")
    summary.section(title, written)
    names = list(table.index.names)
    rows = []
    for index, values in table.iterrows():
        keys = dict(zip(names, index if isinstance(index, tuple) else (index,)))
        # the paper's rows are plain detectors; a refined pipeline is its own row without a paper value
        pipeline = pipeline_name(keys["detector"], keys.get("refiner", "none"))
        rows.append(("P_w in 0–1 px", _row_label(index, names), _percent(values["bin_0_1.P_w"]),
                     f"{stem}.{pipeline}.bin_0_1.P_w"))
    summary.headlines(rows)


def _first_ok(data: pd.DataFrame, detector: str, metric: str) -> float:
    """The metric of the detector's first ok record of the plain pipeline (pytorch, no refiner); NaN if none."""
    if data.empty or metric not in data.columns:
        return float("nan")
    mine = data[(data["detector"] == detector) & (data["status"] == "ok")]
    for column, value in (("backend", "pytorch"), ("refiner", "none")):
        if column in mine.columns:
            mine = mine[mine[column].fillna(value) == value]
    values = pd.to_numeric(mine[metric], errors="coerce").dropna()
    return float(values.iloc[0]) if len(values) else float("nan")


def _fig13ab(summary: Summary, frame: pd.DataFrame, out: Path) -> None:
    title = "Fig. 13 (a) against (b): LightPointNet trained without and with corruptions"
    clean, mixed = stills(frame, "none"), stills(frame, "mixed")
    rows = []
    for training, detector in FIG13_TRAININGS:
        on_clean, on_mixed = (_first_ok(data, detector, "bin_0_1.mean3") for data in (clean, mixed))
        rows.append({"training": training, "detector": detector, f"bin_0_1.mean3{VARIANT}clean": on_clean,
                     f"bin_0_1.mean3{VARIANT}mixed": on_mixed, "Δ bin_0_1.mean3": on_mixed - on_clean,
                     f"bin_gt_20.mean3{VARIANT}mixed": _first_ok(mixed, detector, "bin_gt_20.mean3")})
    table = pd.DataFrame(rows).set_index(["training", "detector"])
    if table.isna().all(axis=None):
        summary.section(title, [], "no records of lightpointnet_clean or lightpointnet on the test stills "
                        "(python -m benchbench -m experiment=fig13ab)")
        return
    written = write_tables(table, out, "fig13ab", caption="Fig. 13 (a) against (b): mean3 x-errors in 0–1 px on "
                           "the clean and the corrupted (mixed) test stills, and misses (over 20 px) on the corrupted.")
    summary.section(title, written, "mean3: the three points' share of x-errors in 0–1 px; Δ: mixed less clean.")
    summary.headlines([
        ("mean3 in 0–1 px, clean stills", "detector=lightpointnet_clean", _percent(table[f"bin_0_1.mean3{VARIANT}clean"].iloc[0]),
         "fig13ab.lightpointnet_clean.clean"),
        ("mean3 in 0–1 px, corruption=mixed", "detector=lightpointnet_clean",
         _percent(table[f"bin_0_1.mean3{VARIANT}mixed"].iloc[0]), "fig13ab.lightpointnet_clean.mixed"),
        ("mean3 in 0–1 px, corruption=mixed", "detector=lightpointnet", _percent(table[f"bin_0_1.mean3{VARIANT}mixed"].iloc[1]),
         "fig13ab.lightpointnet.mixed"),
    ])


def _tab4(summary: Summary, frame: pd.DataFrame, out: Path) -> None:
    title = "Tab. 4: ΔD and implausible detections per sequence, detector and tracker"
    try:
        table = tab4(frame)
    except (ValueError, KeyError) as exc:
        summary.section(title, [], f"no records for Tab. 4 ({exc})")
        return
    written = write_tables(by_pipeline(paper_tab4_delta(table)), out, "tab4_delta", best_within="sequence", caption="Tab. 4, "
                           "ΔD: per sequence, detector and tracker the error of ΔD (D's error less its mean over the "
                           "sequence), the bias it leaves out, D's gain (its slope, 95% interval and whether that is "
                           f"known: the interval within ±{GAIN_CI_MEASURED}; wider, the sequence moves too little for its "
                           "noise to measure a gain), and D's jitter.")
    written += write_tables(by_pipeline(paper_tab4(table)), out, "tab4", best_within="sequence", caption="Tab. 4: implausible "
                            "detections per sequence and detector (share of frames breaking any rule and each rule "
                            "of Tab. 3), and the error of D under each tracker.")
    summary.section(title, written,
                    f"{len(table)} rows; ΔD first (tab4_delta), then the paper's implausible detections (tab4), whose "
                    "counts come from its own video: paper value –.")


def _tab5(summary: Summary, frame: pd.DataFrame, out: Path) -> None:
    title = "Tab. 5: size and speed per detector, backend and precision"
    speed = speed_runs(frame)
    try:
        table = tab5(speed)
        pipeline = tab5(speed, "pipeline")
    except (ValueError, KeyError) as exc:
        summary.section(title, [], f"no records for Tab. 5 ({exc})")
        return
    summary.section(title, write_tables(table, out, "tab5", caption="Tab. 5: size and speed per detector, backend "
                                        "and precision."))
    # sizes do not depend on the run: any ok record of the detector alone counts (PoseResNet has no speed run);
    # a refiner adds its own to a refined pipeline's
    ok = frame[(frame["status"] == "ok") & (frame["refiner"] == "none")]
    rows = []
    for detector in ("lightpointnet", "poseresnet"):
        mine = ok[ok["detector"] == detector]
        for metric, quantity, unit, scale in (("params", "parameters", "M", 1e6),
                                              ("macs.paper_counter", "FLOPs (paper's counter)", "G", 1e9)):
            key = f"tab5.{detector}.{metric}"
            if detector == "poseresnet" and key not in PAPER_VALUES:
                continue
            value = pd.to_numeric(mine[metric], errors="coerce").dropna() if metric in mine.columns else pd.Series()
            rows.append((quantity, f"detector={detector}", _scaled(unit, scale)(value.iloc[0]) if len(value) else MISSING, key))
    names = list(pipeline.index.names)
    column = "fps.pipeline"
    for index, values in pipeline.iterrows():
        keys = dict(zip(names, index if isinstance(index, tuple) else (index,)))
        if keys.get("detector") != "lightpointnet":
            continue
        variant = keys.get("backend", "") if keys.get("backend") == "pytorch" else f"{keys.get('backend')} {keys.get('precision')}"
        rows.append(("pipeline FPS", _row_label(index, names), _scaled("FPS", 1, 1)(values[column]),
                     f"tab5.lightpointnet.{variant}.pipeline_fps"))
    if not any(k.get("backend") == "tensorrt" for k in
               (dict(zip(names, i if isinstance(i, tuple) else (i,))) for i in pipeline.index)):
        rows.append(("pipeline FPS", "detector=lightpointnet, backend=tensorrt, precision=int8",
                     "– (no ok record)", "tab5.lightpointnet.tensorrt int8.pipeline_fps"))
    summary.headlines(rows)


def _precision(summary: Summary, frame: pd.DataFrame, out: Path) -> None:
    title = "Precision: accuracy of each backend and precision, and its change against pytorch fp32"
    try:
        table = precision_changes(speed_runs(frame))
    except (ValueError, KeyError) as exc:
        summary.section(title, [], f"no records for the precision table ({exc})")
        return
    summary.section(title, write_tables(table, out, "precision"),
                    f"{len(table)} rows; the paper publishes no accuracy per precision: paper value –.")


def write_paper(roots: list[Path], out: Path, figures: bool = True, progress: bool = False) -> Path:
    """Every table and figure of the paper from the records under `roots` into `out`; returns paper.md's path.

    With `progress`, bars on stderr count the records read and the tables written.
    """
    folders = records_folders(roots)
    frame = load_records(folders, progress) if folders else pd.DataFrame()
    out.mkdir(parents=True, exist_ok=True)
    summary = Summary(folders)
    steps: list[tuple[str, Callable[[], None]]] = [
        ("Fig. 9", lambda: _bins(summary, frame, "Fig. 9", "none", out, figures)),
        ("Fig. 13", lambda: _bins(summary, frame, "Fig. 13", "mixed", out, figures)),
        ("Fig. 13 (a), (b)", lambda: _fig13ab(summary, frame, out)),
        ("Tab. 4", lambda: _tab4(summary, frame, out)),
        ("Tab. 5", lambda: _tab5(summary, frame, out)),
        ("precision", lambda: _precision(summary, frame, out)),
    ]
    with tqdm(steps, desc="writing tables", unit="table", disable=not progress, file=sys.stderr) as bar:
        for name, step in bar:
            bar.set_postfix_str(name)
            step()
    path = out / "paper.md"
    path.write_text(summary.text())
    return path
