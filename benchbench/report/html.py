"""A table as one static HTML page: sortable by column, filterable by row key, figures and records linked.

The page needs no server and fetches nothing: style and script are inlined, and the figures, record
files and run folders it links lie beside it (relative links). Its view lives in the URL hash,
`#sort=<column>&dir=desc&<row key>=<value>`, so that a sorted and filtered view can be bookmarked;
when its script has run, <body> carries data-ready="1" and data-broken-images (images that failed).
"""

from __future__ import annotations

import math
import os
from numbers import Real
from html import escape
from pathlib import Path
from typing import Sequence
from urllib.parse import quote

import pandas as pd

from benchbench.report.cells import MISSING, format_cells
from benchbench.report.columns import column_spec
from benchbench.run.records import read_record

STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border-bottom: 1px solid #ddd; padding: 0.2em 0.6em; vertical-align: top; }
th[data-column] { cursor: pointer; user-select: none; white-space: nowrap; }
th[aria-sort="ascending"]::after { content: " ▲"; }
th[aria-sort="descending"]::after { content: " ▼"; }
td.num { text-align: right; white-space: nowrap; }
td.best { font-weight: bold; }
ul.records { margin: 0; padding: 0; list-style: none; font-size: 90%; }
.missing { color: #888; }
form label { margin-right: 1em; }
figure { display: inline-block; margin: 0 1em 1em 0; }
figure img { max-width: 100%; }
"""

SCRIPT = """
(function () {
  const table = document.getElementById("results");
  const body = table.tBodies[0];
  const rows = Array.from(body.rows);  // the report's order, restored when no column is sorted
  const heads = Array.from(table.tHead.rows[0].cells);
  const selects = Array.from(document.querySelectorAll("select[data-column]"));
  const state = () => new URLSearchParams(location.hash.slice(1));
  const cell = (row, k) => { const c = row.cells[k]; return c.dataset.value ?? c.textContent.trim(); };
  const number = (text) => (text === "" ? NaN : Number(text));
  function compare(a, b, dir) {
    const missing = (t) => t === "" || t === "\\u2013";
    if (missing(a) || missing(b)) return missing(a) - missing(b);  // missing last either way
    const x = number(a), y = number(b);
    const order = Number.isFinite(x) && Number.isFinite(y) ? x - y
      : a.localeCompare(b, undefined, {numeric: true});
    return dir * order;
  }
  function apply() {
    const s = state();
    const k = heads.findIndex((h) => h.dataset.column !== undefined && h.dataset.column === s.get("sort"));
    const dir = s.get("dir") === "desc" ? -1 : 1;
    const order = rows.slice();
    if (k >= 0) order.sort((a, b) => compare(cell(a, k), cell(b, k), dir));
    heads.forEach((h, i) => h.dataset.column !== undefined
      && h.setAttribute("aria-sort", i === k ? (dir > 0 ? "ascending" : "descending") : "none"));
    // null: no filter; a key may be the empty string, so the first option ("all") is told by position
    const wanted = selects.map((sel) => s.get(sel.dataset.column));
    selects.forEach((sel, i) => {
      sel.selectedIndex = Math.max(0, Array.from(sel.options).findIndex((o, j) => j > 0 && o.value === wanted[i]));
    });
    const shown = order.filter((row) => selects.every((sel, i) => wanted[i] === null
      || row.cells[Number(sel.dataset.index)].dataset.key === wanted[i]));
    body.replaceChildren(...shown);
    document.getElementById("shown").textContent = shown.length + " of " + rows.length + " rows";
  }
  function go(changes) {
    const s = state();
    for (const [name, value] of Object.entries(changes)) value === null ? s.delete(name) : s.set(name, value);
    history.replaceState(null, "", "#" + s.toString());
    apply();
  }
  heads.forEach((h) => h.dataset.column !== undefined && h.addEventListener("click", () => {
    const s = state();
    const again = s.get("sort") === h.dataset.column && s.get("dir") !== "desc";
    go({sort: h.dataset.column, dir: again ? "desc" : "asc"});
  }));
  selects.forEach((sel) => sel.addEventListener("change",
    () => go({[sel.dataset.column]: sel.selectedIndex === 0 ? null : sel.value})));
  window.addEventListener("hashchange", apply);
  apply();
  // after every image has loaded or failed: an image without pixels did not load
  window.addEventListener("load", () => {
    const broken = Array.from(document.images).filter((img) => !img.complete || img.naturalWidth === 0);
    document.body.dataset.brokenImages = String(broken.length);
    document.body.dataset.ready = "1";
  });
})();
"""


def link(target: Path, page_dir: Path, folder: bool = False) -> str:
    """The relative URL of a file (or, with a trailing slash, a folder) as seen from a page in page_dir."""
    relative = Path(os.path.relpath(target.resolve(), page_dir.resolve())).as_posix()
    return quote(relative) + ("/" if folder else "")


def run_folder(record_file: Path) -> Path | None:
    """A record's run folder where it was written, else at the same place under the record's results folder.

    Runs are written to <output.dir>/runs/... and records to <output.dir>/records (conf/config.yaml),
    so a results folder that was moved or copied keeps its runs beside its records; None if neither exists.
    """
    written = read_record(record_file).get("artifacts", {}).get("run_dir")
    if not written:
        return None
    parts = Path(written).parts
    candidates = [Path(written)]
    if "runs" in parts:
        candidates.append(record_file.parent.parent.joinpath(*parts[len(parts) - 1 - parts[::-1].index("runs"):]))
    return next((c for c in candidates if c.is_dir()), None)


def records_cell(files: Sequence[str], page_dir: Path) -> str:
    """One row's record files and run folders as a list of relative links."""
    items = []
    for name in files:
        path = Path(name)
        run = run_folder(path)
        run_link = (f'<a href="{escape(link(run, page_dir, folder=True))}">run</a>' if run is not None
                    else '<span class="missing" title="no run folder here">run</span>')
        items.append(f'<li><a href="{escape(link(path, page_dir))}">{escape(path.stem)}</a> · {run_link}</li>')
    return f'<ul class="records">{"".join(items)}</ul>'


def _raw(value: object) -> str:
    """A cell's raw number for sorting (more digits than shown), or '' where it has none."""
    return repr(float(value)) if isinstance(value, Real) and not math.isnan(value) else ""


def table_html(table: pd.DataFrame, records: Sequence[Sequence[str]], page_dir: Path,
               best_within: str | None = None) -> str:
    """The filter selects and the <table>: one row per table row, cells as in the Markdown, records linked."""
    cells = format_cells(table, best_within)
    filters = []
    for k, name in enumerate(cells.index_names):
        values = sorted({row[k] for row in cells.index})
        options = "".join(f'<option value="{escape(v)}">{escape(v) or "(empty)"}</option>' for v in values)
        filters.append(f'<label>{escape(name)} <select data-column="{escape(name)}" data-index="{k}">'
                       f'<option value="">all</option>{options}</select></label>')
    heads = [f'<th data-column="{escape(name)}">{escape(name)}</th>' for name in cells.index_names]
    heads += [f'<th data-column="{escape(c)}" title="{escape(c)}">{escape(column_spec(c).text)}</th>'
              for c in cells.columns]
    heads.append("<th>records</th>")
    body = []
    for r, (keys, texts, marks) in enumerate(zip(cells.index, cells.values, cells.best)):
        tds = [f'<td data-key="{escape(k)}">{escape(k)}</td>' for k in keys]
        for j, (text, best) in enumerate(zip(texts, marks)):
            classes = " ".join(c for c, on in (("num", cells.numeric[j]), ("best", best),
                                               ("missing", text == MISSING)) if on)
            value = f' data-value="{_raw(table[cells.columns[j]].iloc[r])}"' if cells.numeric[j] else ""
            tds.append(f'<td class="{classes}"{value}>{escape(text)}</td>')
        tds.append(f"<td>{records_cell(records[r], page_dir)}</td>")
        body.append(f'<tr>{"".join(tds)}</tr>')
    return (f'<form>{"".join(filters)}<span id="shown"></span></form>\n'
            f'<table id="results"><thead><tr>{"".join(heads)}</tr></thead>\n'
            f'<tbody>\n{chr(10).join(body)}\n</tbody></table>')


def figure_html(figure: Path, page_dir: Path) -> str:
    """A figure shown from its file beside the page, linked to its PDF and PNG where they exist."""
    others = [f'<a href="{escape(link(figure.with_suffix(s), page_dir))}">{s[1:].upper()}</a>'
              for s in (".pdf", ".png") if figure.with_suffix(s).exists()]
    caption = escape(figure.stem) + (f" ({', '.join(others)})" if others else "")
    return (f'<figure><img src="{escape(link(figure, page_dir))}" alt="{escape(figure.stem)}">'
            f"<figcaption>{caption}</figcaption></figure>")


def write_page(table: pd.DataFrame, records: Sequence[Sequence[str]], path: Path, title: str,
               figures: Sequence[Path] = (), best_within: str | None = None) -> Path:
    """The table (its rows' record files in `records`) and the figures as one self-contained page at `path`."""
    if len(records) != len(table):
        raise ValueError(f"{len(records)} lists of records for {len(table)} table rows")
    page_dir = path.parent
    page_dir.mkdir(parents=True, exist_ok=True)
    shown = "\n".join(figure_html(f, page_dir) for f in figures)
    path.write_text(f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{escape(title)}</title>
<style>{STYLE}</style>
</head>
<body>
<h1>{escape(title)}</h1>
<p>Click a header to sort (again: descending); the view is kept in the address (#sort=…&amp;dir=…&amp;key=…).
Bold: the best value of a column. Written by python -m benchbench.report.</p>
{table_html(table, records, page_dir, best_within)}
{shown}
<script>{SCRIPT}</script>
</body>
</html>
""")
    return path
