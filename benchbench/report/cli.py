"""python -m benchbench.report: tables (Markdown, LaTeX, CSV, an HTML page) and figures from run records."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchbench.records.table import load_records
from benchbench.report.cells import to_markdown
from benchbench.report.figures import write_bins_figures
from benchbench.report.grouping import RECORDS
from benchbench.report.reference import reference_dir, with_reference_rows
from benchbench.report.table_files import write_tables
from benchbench.report.tables import DEFAULT_BY, DEFAULT_METRICS, make_table, tab4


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
        written.extend(write_bins_figures(frame, by, out / "bins", progress=args.html))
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

