"""A table as one static HTML page: sortable by column, filterable by row key, figures and records linked.

The page needs no server and fetches nothing: style and script are inlined, and the figures, record
files and run folders it links lie beside it (relative links). Its view lives in the URL hash,
`#sort=<column>&dir=desc&<row key>=<value>`, so that a sorted and filtered view can be bookmarked;
when its script has run, <body> carries data-ready="1", data-broken-images (images that failed) and
data-first-screen (the columns of the first table whose header lies wholly inside the window).

Rows are set in one section per data (dataset, corruption, their options, limit), headed by what its
rows share; a table shows one sticky column of the keys that tell its rows apart and only the metrics
its rows have, so that the headline numbers fill the first screen.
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

from benchbench.records.files import read_record
from benchbench.report.blocks import block_labels, is_data_key
from benchbench.report.cells import MISSING, Cells, format_cells
from benchbench.report.columns import column_spec

STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1em 1.5em; color: #222; }
h1 { font-size: 130%; margin: 0 0 0.2em; }
h2 { font-size: 110%; margin: 1.2em 0 0.3em; }
h2 small { font-weight: normal; color: #666; }
p.note { margin: 0 0 0.5em; color: #555; font-size: 90%; }
.scroll { overflow-x: auto; max-width: 100%; }
table { border-collapse: separate; border-spacing: 0; }
th, td { border-bottom: 1px solid #ddd; padding: 0.2em 0.5em; vertical-align: top; background: #fff; }
th { font-weight: 600; font-size: 90%; vertical-align: bottom; }
th[data-column] { cursor: pointer; user-select: none; max-width: 6.5em; }
th[aria-sort="ascending"]::after { content: " ▲"; }
th[aria-sort="descending"]::after { content: " ▼"; }
/* the row's key stays in view while the metrics scroll past it */
th.key, td.key { position: sticky; left: 0; z-index: 1; white-space: nowrap; max-width: none;
                 border-right: 1px solid #ccc; }
td.num { text-align: right; white-space: nowrap; }
td.best { font-weight: bold; }
ul.records { margin: 0; padding: 0; list-style: none; font-size: 85%; white-space: nowrap; }
.missing { color: #888; }
form label { margin-right: 1em; }
figure { display: inline-block; margin: 0 1em 1em 0; }
figure img { max-width: 100%; }
"""

SCRIPT = """
(function () {
  const tables = Array.from(document.querySelectorAll("table.results"));
  const original = new Map(tables.map((t) => [t, Array.from(t.tBodies[0].rows)]));  // the report's order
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
    const dir = s.get("dir") === "desc" ? -1 : 1;
    // null: no filter; a key may be the empty string, so the first option ("all") is told by position
    const wanted = selects.map((sel) => s.get(sel.dataset.column));
    selects.forEach((sel, i) => {
      sel.selectedIndex = Math.max(0, Array.from(sel.options).findIndex((o, j) => j > 0 && o.value === wanted[i]));
    });
    let shown = 0, total = 0;
    for (const table of tables) {
      const heads = Array.from(table.tHead.rows[0].cells);
      const k = heads.findIndex((h) => h.dataset.column !== undefined && h.dataset.column === s.get("sort"));
      const order = original.get(table).slice();
      if (k >= 0) order.sort((a, b) => compare(cell(a, k), cell(b, k), dir));
      heads.forEach((h, i) => h.dataset.column !== undefined
        && h.setAttribute("aria-sort", i === k ? (dir > 0 ? "ascending" : "descending") : "none"));
      const kept = order.filter((row) => selects.every((sel, i) => wanted[i] === null
        || row.dataset["k" + sel.dataset.index] === wanted[i]));
      table.tBodies[0].replaceChildren(...kept);
      table.closest("section").hidden = kept.length === 0;
      shown += kept.length;
      total += order.length;
    }
    document.getElementById("shown").textContent = shown + " of " + total + " rows";
  }
  function go(changes) {
    const s = state();
    for (const [name, value] of Object.entries(changes)) value === null ? s.delete(name) : s.set(name, value);
    history.replaceState(null, "", "#" + s.toString());
    apply();
  }
  document.querySelectorAll("th[data-column]").forEach((h) => h.addEventListener("click", () => {
    const s = state();
    const again = s.get("sort") === h.dataset.column && s.get("dir") !== "desc";
    go({sort: h.dataset.column, dir: again ? "desc" : "asc"});
  }));
  selects.forEach((sel) => sel.addEventListener("change",
    () => go({[sel.dataset.column]: sel.selectedIndex === 0 ? null : sel.value})));
  window.addEventListener("hashchange", apply);
  apply();
  // what the first screen shows: the columns whose header lies wholly inside the window
  const inView = (el) => { const r = el.getBoundingClientRect();
    return r.width > 0 && r.left >= 0 && r.right <= innerWidth && r.bottom <= innerHeight; };
  const first = tables.find((t) => !t.closest("section").hidden);
  document.body.dataset.firstScreen = first ? Array.from(first.tHead.rows[0].cells)
    .filter(inView).map((h) => h.dataset.column).join(",") : "";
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
    """A record's run folder where it was written (a relative one under the record's results folder), else at
    the same place under the record's results folder.

    Runs are written to <output.dir>/runs/... and records to <output.dir>/records (conf/config.yaml),
    so a results folder that was moved or copied keeps its runs beside its records; None if neither exists.
    """
    written = read_record(record_file).artifacts.get("run_dir")
    if not written:
        return None
    # a relative path is relative to the results folder (output.dir) that holds records/
    path = Path(written) if Path(written).is_absolute() else record_file.parent.parent / written
    parts = path.parts
    candidates = [path]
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


def _filters(cells: Cells, keys: list[int]) -> str:
    """A select per row key that varies, to keep only the rows of one value; and the count of rows shown."""
    filters = []
    for k in keys:
        name = cells.index_names[k]
        values = sorted({row[k] for row in cells.index})
        options = "".join(f'<option value="{escape(v)}">{escape(v) or "(empty)"}</option>' for v in values)
        filters.append(f'<label>{escape(name)} <select data-column="{escape(name)}" data-index="{k}">'
                       f'<option value="">all</option>{options}</select></label>')
    return f'<form>{"".join(filters)}<span id="shown"></span></form>'


def _block_table(table: pd.DataFrame, cells: Cells, rows: list[int], keys: list[int],
                 records: Sequence[Sequence[str]], page_dir: Path) -> str:
    """The <table> of one block of rows: one sticky column of the `keys` (those that tell its rows apart),
    the metrics that any of its rows has, and the records."""
    columns = [j for j in range(len(cells.columns)) if any(cells.values[r][j] != MISSING for r in rows)]
    key_name = ", ".join(cells.index_names[k] for k in keys)
    heads = [f'<th class="key" data-column="{escape(key_name)}">{escape(key_name)}</th>'] if keys else []
    heads += [f'<th data-column="{escape(cells.columns[j])}" title="{escape(cells.columns[j])}">'
              f'{escape(column_spec(cells.columns[j]).text)}</th>' for j in columns]
    heads.append("<th>records</th>")
    body = []
    for r in rows:
        every_key = "".join(f' data-k{k}="{escape(v)}"' for k, v in enumerate(cells.index[r]))
        text = ", ".join(cells.index[r][k] for k in keys)
        tds = [f'<td class="key">{escape(text)}</td>'] if keys else []
        for j in columns:
            value, best = cells.values[r][j], cells.best[r][j]
            classes = " ".join(c for c, on in (("num", cells.numeric[j]), ("best", best),
                                               ("missing", value == MISSING)) if on)
            raw = f' data-value="{_raw(table[cells.columns[j]].iloc[r])}"' if cells.numeric[j] else ""
            tds.append(f'<td class="{classes}"{raw}>{escape(value)}</td>')
        tds.append(f"<td>{records_cell(records[r], page_dir)}</td>")
        body.append(f'<tr{every_key}>{"".join(tds)}</tr>')
    return (f'<div class="scroll"><table class="results"><thead><tr>{"".join(heads)}</tr></thead>\n'
            f'<tbody>\n{chr(10).join(body)}\n</tbody></table></div>')


def table_html(table: pd.DataFrame, records: Sequence[Sequence[str]], page_dir: Path,
               best_within: str | None = None) -> str:
    """The filter selects and one section per block of rows measured on the same data, headed by what its rows
    share: each a <table> of the keys that vary in it, its metrics and its records (linked)."""
    cells = format_cells(table, best_within)
    labels = block_labels(table, [best_within] if best_within else []).tolist()
    blocks: dict[str, list[int]] = {}
    for r, label in enumerate(labels):
        blocks.setdefault(label, []).append(r)
    varying = [k for k in range(len(cells.index_names)) if len({row[k] for row in cells.index}) > 1]
    sections = []
    for n, rows in enumerate(blocks.values()):
        within = [k for k in varying if len({cells.index[r][k] for r in rows}) > 1]
        # a single row is still named by what tells rows apart elsewhere (its detector), or, the one row of
        # the page, by all its keys
        keys = within or [k for k in varying if not is_data_key(cells.index_names[k])][:1] or varying[:1] \
            or list(range(len(cells.index_names)))
        shared = [f"{cells.index_names[k]}={cells.index[rows[0]][k]}" for k in varying
                  if k not in keys and cells.index[rows[0]][k] != MISSING]  # an option the data lacks says nothing
        heading = ", ".join(shared) or "all rows"
        sections.append(f'<section id="block-{n}"><h2>{escape(heading)} <small>({len(rows)} '
                        f'{"row" if len(rows) == 1 else "rows"})</small></h2>\n'
                        f"{_block_table(table, cells, rows, keys, records, page_dir)}</section>")
    constant = [f"{cells.index_names[k]}={cells.index[0][k]}" for k in range(len(cells.index_names))
                if k not in varying] if len(table) > 1 else []
    note = f'<p class="note">Every row: {escape(", ".join(constant))}.</p>' if constant else ""
    return f"{_filters(cells, varying)}\n{note}\n" + "\n".join(sections)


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
<p class="note">One table per data; bold: the best value of a column among its rows. Click a header to sort
(again: descending); the view is kept in the address (#sort=…&amp;dir=…&amp;key=…). Written by
python -m benchbench.report.</p>
{table_html(table, records, page_dir, best_within)}
{shown}
<script>{SCRIPT}</script>
</body>
</html>
""")
    return path
