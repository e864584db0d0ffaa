"""python -m benchbench.report: tables (Markdown, LaTeX, CSV) and figures from run records."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Iterable

import pandas as pd

from benchbench.metrics.bins import BIN_NAMES
from benchbench.metrics.sequence import implausibility_table
from benchbench.run.records import iter_record_files, read_record
from benchbench.run.summary import HEADLINE_METRICS

DEFAULT_BY: tuple[str, ...] = ("detector", "tracker", "corruption")
DEFAULT_METRICS: tuple[str, ...] = HEADLINE_METRICS
MISSING = "–"
"""How a value that a record does not have is shown: never as zero."""


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts as one level of dot-separated keys."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def record_row(record: dict[str, Any]) -> dict[str, Any]:
    """One record as one flat row: axes by name, status, metrics by their names, config under cfg."""
    row: dict[str, Any] = {"key": record["key"], "status": record["status"], "error": record.get("error")}
    row.update(record.get("axes", {}))
    row.update(flatten(record.get("config", {}), "cfg."))
    row.update(record.get("metrics", {}))
    row["finished"] = record.get("finished")
    return row


def load_records(paths: Iterable[str | Path]) -> pd.DataFrame:
    """Every record under the given files or folders as one DataFrame, one row per record."""
    files = iter_record_files(paths)
    rows, bad = [], []
    for path in files:
        try:
            rows.append(record_row(read_record(path)))
        except ValueError as exc:
            bad.append(str(exc))
    if bad:
        print("benchbench.report: skipped files that are not records:\n  " + "\n  ".join(bad), file=sys.stderr)
    return pd.DataFrame(rows)


def resolve_column(frame: pd.DataFrame, name: str) -> str:
    """The column a --by/--metrics name means: itself, or the config option cfg.<name>."""
    for candidate in (name, f"cfg.{name}"):
        if candidate in frame.columns:
            return candidate
    return name


def make_table(frame: pd.DataFrame, by: list[str], metrics: list[str], include_all: bool = False) -> pd.DataFrame:
    """Rows chosen by `by`, columns `metrics`; records of one row are averaged; missing stays NaN."""
    if frame.empty:
        raise ValueError("no records found")
    data = frame if include_all else frame[frame["status"] == "ok"]
    if data.empty:
        raise ValueError(f"no ok records among {len(frame)} (use --all to show failed and unavailable runs)")
    by_cols = [resolve_column(data, b) for b in by]
    unknown = [b for b, c in zip(by, by_cols) if c not in data.columns]
    if unknown:
        raise ValueError(f"--by {', '.join(unknown)}: no such column; records have axes and cfg.* options")
    data = data.copy()
    for metric in metrics:
        if resolve_column(data, metric) not in data.columns:
            data[metric] = float("nan")
    metric_cols = [resolve_column(data, m) for m in metrics]
    data[metric_cols] = data[metric_cols].apply(pd.to_numeric, errors="coerce")
    grouped = data.groupby(by_cols, dropna=False, sort=True)
    table = grouped[metric_cols].mean()
    table.columns = metrics
    if include_all:
        table.insert(0, "status", grouped["status"].agg(lambda s: "/".join(sorted(set(s)))))
    table.index.names = by
    return table


def tab4(frame: pd.DataFrame) -> pd.DataFrame:
    """Tab. 4 of the paper: per sequence, detector and tracker, frames and implausible detections."""
    tables = []
    for _, row in frame[frame["status"] == "ok"].iterrows():
        per_sequence = {key: value for key, value in row.items() if "@" in str(key) and pd.notna(value)}
        if per_sequence:
            table = implausibility_table(per_sequence).reset_index()
            table["detector"], table["tracker"] = row["detector"], row["tracker"]
            tables.append(table)
    if not tables:
        raise ValueError("no ok records of sequences (run e.g. python -m benchbench dataset=synthetic_sequences)")
    return pd.concat(tables).groupby(["sequence", "detector", "tracker"], sort=True).mean()


def write_tables(table: pd.DataFrame, out_dir: Path, stem: str = "table") -> list[Path]:
    """The table as Markdown, LaTeX and CSV; missing values written as such, not as zero."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{stem}.md", out_dir / f"{stem}.tex", out_dir / f"{stem}.csv"]
    paths[0].write_text(to_markdown(table) + "\n")
    paths[1].write_text(table.to_latex(na_rep=MISSING, float_format=_latex_float, escape=True))
    table.to_csv(paths[2], na_rep="")
    return paths


def to_markdown(table: pd.DataFrame) -> str:
    """Markdown with 4 significant digits and MISSING for values a record lacks."""
    shown = table.reset_index().map(lambda v: MISSING if _isnan(v) else (f"{v:.4g}" if isinstance(v, float) else v))
    return shown.to_markdown(index=False)


def _isnan(value: Any) -> bool:
    """True for float NaN (and None)."""
    return value is None or (isinstance(value, float) and value != value)


def _label(value: Any) -> str:
    """A row key as text: MISSING for NaN, whole floats without their .0."""
    if _isnan(value):
        return MISSING
    return str(int(value)) if isinstance(value, float) and value.is_integer() else str(value)


def _latex_float(value: float) -> str:
    """4 significant digits."""
    return f"{value:.4g}"


def bins_figure(frame: pd.DataFrame, by: list[str], point: str, path: Path) -> Path | None:
    """Stacked bars of the x-error bins of one point (or mean3) per row, like Fig. 9 and 13; None if no bins."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = [f"{b}.{point}" for b in BIN_NAMES]
    table = make_table(frame, by, columns)
    if table[columns].isna().all().all():
        return None
    labels = [" / ".join(map(_label, idx if isinstance(idx, tuple) else (idx,))) for idx in table.index]
    fig, ax = plt.subplots(figsize=(max(6, 0.9 * len(labels) + 2), 4))
    bottom = pd.Series(0.0, index=table.index)
    for column, name, colour in zip(columns, ("0-1 px", "1-5 px", "5-20 px", "miss"), ("#2b8a3e", "#74b816", "#f59f00", "#e03131")):
        values = table[column].fillna(0.0) * 100
        ax.bar(labels, values, bottom=bottom, label=name, color=colour)
        bottom = bottom + values
    ax.set_ylabel(f"share of {point} x-errors [%]")
    ax.set_xlabel(" / ".join(by))
    ax.set_ylim(0, 100)
    # Outside the axes: bars reach 100%, so any corner inside would hide one of them.
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    plt.setp(ax.get_xticklabels(), rotation=30, ha="right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    """Read records, print the Markdown table, write the table files and figures."""
    parser = argparse.ArgumentParser(
        prog="python -m benchbench.report",
        description="Read benchbench run records (JSON, searched recursively) into one table and write it "
        "as Markdown, LaTeX and CSV, plus PNG figures of the error bins. Records of the same row are "
        "averaged; a metric a record lacks is shown as '–', never as zero.",
    )
    parser.add_argument("paths", nargs="+", help="record files or folders holding them (e.g. results/)")
    parser.add_argument("--by", default=",".join(DEFAULT_BY), help="comma-separated row keys: axes (detector, "
                        "tracker, corruption, backend, dataset, roi) or config options (corruption.severity); "
                        "default: %(default)s")
    parser.add_argument("--metrics", default=",".join(DEFAULT_METRICS), help="comma-separated metric names "
                        "(DESIGN.md: bin_0_1.P_w, implausible_rate, macs, ...); default: %(default)s")
    parser.add_argument("--out", type=Path, default=None, help="folder for table.md/.tex/.csv and figures "
                        "(default: <first path>/report)")
    parser.add_argument("--all", action="store_true", help="include failed and unavailable runs, with a status column")
    parser.add_argument("--no-figures", action="store_true", help="write tables only")
    parser.add_argument("--table", choices=("metrics", "tab4", "tab5", "precision"), default="metrics",
                        help="metrics: the --by/--metrics table; tab4: the paper's Tab. 4 (rows sequence × detector "
                        "× tracker; frames, implausible detections and rates per rule, tracker verdicts, "
                        "displacement RMSE); tab5: the paper's Tab. 5 (rows detectors; params, "
                        "MACs, FLOPs, FPS per backend and precision); precision: accuracy of each backend/precision "
                        "and its change against pytorch fp32 on the same data (default: %(default)s)")
    parser.add_argument("--fps", choices=("throughput", "latency", "pipeline"), default="throughput",
                        help="what Tab. 5's FPS shows: batch-16 throughput (the paper's batch), 1000 / batch-1 "
                        "median latency, or the end-to-end pipeline rate (default: %(default)s)")
    args = parser.parse_args(argv)
    try:
        frame = load_records(args.paths)
        if args.table == "metrics":
            table = make_table(frame, _split(args.by), _split(args.metrics), include_all=args.all)
        elif args.table == "tab4":
            table = tab4(frame)
        else:
            from benchbench.report.tab5 import precision_changes, tab5

            table = tab5(frame, args.fps) if args.table == "tab5" else precision_changes(frame)
    except (ValueError, FileNotFoundError) as exc:
        print(f"benchbench.report: {exc}", file=sys.stderr)
        return 2
    out = args.out or Path(args.paths[0]) / "report"
    written = write_tables(table, out, "table" if args.table == "metrics" else args.table)
    if not args.no_figures and args.table == "metrics":
        for point in ("mean3", "P_w", "P_r1"):
            written.extend(p for p in [bins_figure(frame, _split(args.by), point, out / f"bins_{point}.png")] if p)
    print(to_markdown(table))
    print("\nwrote " + ", ".join(map(str, written)))
    return 0


def _split(text: str) -> list[str]:
    """Comma-separated names as a list, blanks dropped."""
    return [part.strip() for part in text.split(",") if part.strip()]

