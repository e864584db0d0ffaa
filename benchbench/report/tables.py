"""python -m benchbench.report: tables (Markdown, LaTeX, CSV, an HTML page) and figures from run records."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Iterable

import pandas as pd
from tqdm import tqdm

from benchbench.metrics.sequence import implausibility_table
from benchbench.report.blocks import data_first
from benchbench.report.cells import to_markdown
from benchbench.report.figures import bin_columns, bins_figure
from benchbench.report.grouping import RECORD, RECORDS, aggregate, honest_by, row_statuses, row_values
from benchbench.report.latex import to_latex
from benchbench.report.reference import SOURCE, reference_dir, with_reference_rows
from benchbench.run.records import iter_record_files, read_record
from benchbench.run.summary import HEADLINE_METRICS

DEFAULT_BY: tuple[str, ...] = ("detector", "tracker", "corruption")
DEFAULT_METRICS: tuple[str, ...] = HEADLINE_METRICS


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


def load_records(paths: Iterable[str | Path], progress: bool = False) -> pd.DataFrame:
    """Every record under the given files or folders as one DataFrame, one row per record, its file under RECORD.

    With `progress`, a bar on stderr counts the files read.
    """
    files = iter_record_files(paths)
    rows, bad = [], []
    for path in tqdm(files, desc="reading records", unit="record", disable=not progress, file=sys.stderr):
        try:
            rows.append({**record_row(read_record(path)), RECORD: str(path)})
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


def row_keys(data: pd.DataFrame, by: list[str] | None) -> list[str]:
    """The columns rows are keyed by: `by`, or by default DEFAULT_BY plus every axis and option that varies,
    those naming the data first.

    Raises ValueError naming the options in which records of one row of an explicit `by` differ.
    """
    if by is None:
        return data_first(honest_by(data, [c for c in DEFAULT_BY if c in data.columns]))
    columns = [resolve_column(data, b) for b in by]
    unknown = [b for b, c in zip(by, columns) if c not in data.columns]
    if unknown:
        raise ValueError(f"--by {', '.join(unknown)}: no such column; records have axes and cfg.* options")
    extra = honest_by(data, columns)[len(columns):]
    if extra:
        raise ValueError(f"--by {','.join(by)} would average records that differ in "
                         f"{', '.join(c.removeprefix('cfg.') for c in extra)}: add them to --by or leave --by out")
    return columns


def make_table(frame: pd.DataFrame, by: list[str] | None, metrics: list[str],
               include_all: bool = False, records: bool = False) -> pd.DataFrame:
    """Rows keyed by `by` (None: every axis and option that varies), n, and each metric's mean (± std over seeds).

    With `records`, a column RECORDS lists each row's record files.
    """
    if frame.empty:
        raise ValueError("no records found")
    data = frame if include_all else frame[frame["status"] == "ok"]
    if data.empty:
        raise ValueError(f"no ok records among {len(frame)} (use --all to show failed and unavailable runs)")
    keys = row_keys(data, by)
    if SOURCE in data.columns and (data[SOURCE] == "reference").any():
        keys.append(SOURCE)  # a reference row says so, and is never averaged with the records read
    data = data.assign(**{m: float("nan") for m in metrics if resolve_column(data, m) not in data.columns})
    table = aggregate(data.rename(columns={resolve_column(data, m): m for m in metrics}), keys, metrics)
    if include_all:
        table.insert(0, "status", row_statuses(data, keys))
    if records:
        table[RECORDS] = row_values(data, keys, RECORD)
    table.index.names = [c.removeprefix("cfg.") for c in keys]
    return table


def tab4(frame: pd.DataFrame, records: bool = False) -> pd.DataFrame:
    """Tab. 4 of the paper: per sequence, detector and tracker, frames and implausible detections.

    With `records`, a column RECORDS lists each row's record files.
    """
    ok = frame[frame["status"] == "ok"]
    per_sequence = [{k: v for k, v in row.items() if "@" in str(k) and pd.notna(v)} for _, row in ok.iterrows()]
    has = pd.Series([bool(p) for p in per_sequence], index=ok.index, dtype=bool)
    if not has.any():
        raise ValueError("no ok records of sequences (run e.g. python -m benchbench dataset=synthetic_sequences)")
    keys = honest_by(ok[has], ["detector", "tracker"])
    carried = keys + [RECORD] if records else keys
    tables = [implausibility_table(values).reset_index().assign(**{c: row[c] for c in carried})
              for (_, row), values in zip(ok.iterrows(), per_sequence) if values]
    rows = pd.concat(tables)
    metrics = [c for c in rows.columns if c != "sequence" and c not in carried]
    table = aggregate(rows, ["sequence"] + keys, metrics)
    if records:
        table[RECORDS] = row_values(rows, ["sequence"] + keys, RECORD)
    table.index.names = [c.removeprefix("cfg.") for c in table.index.names]
    return table


def write_tables(table: pd.DataFrame, out_dir: Path, stem: str = "table", best_within: str | None = None,
                 caption: str | None = None) -> list[Path]:
    """The table as Markdown and LaTeX (readable, rounded, best in bold, the float's caption beginning with
    `caption`) and CSV (raw); missing never zero."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{stem}.md", out_dir / f"{stem}.tex", out_dir / f"{stem}.csv"]
    paths[0].write_text(to_markdown(table, best_within) + "\n")
    paths[1].write_text(to_latex(table, best_within, caption))
    table.to_csv(paths[2], na_rep="")
    return paths


def main(argv: list[str] | None = None) -> int:
    """Read records, print the Markdown table, write the table files and figures."""
    parser = argparse.ArgumentParser(
        prog="python -m benchbench.report",
        description="Read benchbench run records (JSON, searched recursively) into one table and write it "
        "as Markdown and LaTeX (readable headers, percentages, best in bold) and CSV (raw values), plus the "
        "error-bin figures as PDF, SVG and PNG (with --html, all on one static page). Only records whose configs differ in nothing but the seed "
        "share a row (mean ± std, n records); a metric a record lacks is shown as '–', never as zero.",
    )
    parser.add_argument("paths", nargs="+", help="record files or folders holding them (e.g. results/)")
    parser.add_argument("--by", default=None, help="comma-separated row keys: axes (detector, tracker, corruption, "
                        "backend, dataset, roi) or config options (corruption.severity); the report stops if "
                        "records of one row would differ in another option. Default: "
                        f"{','.join(DEFAULT_BY)} plus every axis and option that varies among the records")
    parser.add_argument("--metrics", default=",".join(DEFAULT_METRICS), help="comma-separated metric names "
                        "(as in a record: bin_0_1.P_w, implausible_rate, macs, ...); default: %(default)s")
    parser.add_argument("--out", type=Path, default=None, help="folder for table.md/.tex/.csv and figures "
                        "(default: <first path>/report)")
    parser.add_argument("--all", action="store_true", help="include failed and unavailable runs, with a status column")
    parser.add_argument("--no-reference", action="store_true", help="do not add the shipped reference records of "
                        "detectors whose runs were unavailable (no weights here; their rows say 'reference' in "
                        "the source column)")
    parser.add_argument("--no-figures", action="store_true", help="write tables only")
    parser.add_argument("--table", choices=("metrics", "tab4", "tab5", "precision"), default="metrics",
                        help="metrics: the --by/--metrics table; tab4: the paper's Tab. 4 (rows sequence × detector "
                        "× tracker; frames, implausible detections and rates per rule, tracker verdicts, "
                        "displacement RMSE); tab5: the paper's Tab. 5 (rows detector × backend × "
                        "precision; params, MACs, FLOPs, FPS; '–' as backend of a detector without a network); precision: accuracy of each backend/precision "
                        "and its change against pytorch fp32 on the same data (default: %(default)s)")
    parser.add_argument("--fps", choices=("throughput", "latency", "pipeline"), default="throughput",
                        help="what Tab. 5's FPS shows: batch-16 throughput (the paper's batch), 1000 / batch-1 "
                        "median latency, or the end-to-end pipeline rate (default: %(default)s)")
    parser.add_argument("--paper", action="store_true", help="write every table and figure of the paper "
                        "(Fig. 9 and 13 bins, Tab. 4, Tab. 5, precision) from every records folder under the "
                        "paths into --out (default: <first path>/paper), with paper.md setting each headline "
                        "number beside the paper's published value; --table, --by and --metrics are not used")
    parser.add_argument("--html", action="store_true", help="also write <table>.html into --out: one static page "
                        "(no server, nothing fetched) with the table sortable by column and filterable by row key, "
                        "the figures, and each row's record files and run folders linked; the view is kept in "
                        "the address (#sort=n&dir=desc&detector=...); not with --paper")
    args = parser.parse_args(argv)
    if args.paper and args.html:
        parser.error("--html writes the page of one table: leave out --paper")
    if args.paper:
        from benchbench.report.paper import write_paper

        try:
            summary = write_paper([Path(p) for p in args.paths], args.out or Path(args.paths[0]) / "paper",
                                  figures=not args.no_figures, progress=True)
        except FileNotFoundError as exc:
            print(f"benchbench.report: {exc}", file=sys.stderr)
            return 2
        print(summary.read_text())
        print(f"wrote {summary.parent}")
        return 0
    try:
        frame = load_records(args.paths, progress=args.html)
        if args.table == "metrics" and not args.no_reference:
            frame = with_reference_rows(frame, load_records([reference_dir()]))
        by = _split(args.by) if args.by else None
        if args.table == "metrics":
            table = make_table(frame, by, _split(args.metrics), include_all=args.all, records=args.html)
        elif args.table == "tab4":
            table = tab4(frame, records=args.html)
        else:
            from benchbench.report.tab5 import precision_changes, tab5

            table = tab5(frame, args.fps, args.all, records=args.html) if args.table == "tab5" \
                else precision_changes(frame, records=args.html)
    except (ValueError, FileNotFoundError) as exc:
        print(f"benchbench.report: {exc}", file=sys.stderr)
        return 2
    records = table.pop(RECORDS).tolist() if args.html else []
    out = args.out or Path(args.paths[0]) / "report"
    # Tab. 4's rows of different sequences are not comparable: its best is per sequence
    best_within = "sequence" if args.table == "tab4" else None
    stem = "table" if args.table == "metrics" else args.table
    written = write_tables(table, out, stem, best_within)
    if not args.no_figures and args.table == "metrics":
        for point in tqdm(("mean3", "P_w", "P_r1"), desc="drawing figures", unit="figure", disable=not args.html,
                          file=sys.stderr):
            written.extend(bins_figure(make_table(frame, by, bin_columns(point)), point, out / f"bins_{point}"))
    if args.html:
        from benchbench.report.html import write_page

        written.append(write_page(table, records, out / f"{stem}.html", f"benchbench report: {stem} of "
                                  + ", ".join(args.paths), [p for p in written if p.suffix == ".svg"], best_within))
    print(to_markdown(table, best_within))
    print("\nwrote " + ", ".join(map(str, written)))
    return 0


def _split(text: str) -> list[str]:
    """Comma-separated names as a list, blanks dropped."""
    return [part.strip() for part in text.split(",") if part.strip()]

