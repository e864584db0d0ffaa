"""The report's HTML page: self-contained, one row per group, sorted and filtered by its URL hash in a real browser."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from benchbench.records.files import read_record, record_path, write_record
from benchbench.records.record import RunRecord
from benchbench.records.table import load_records
from benchbench.report.cli import main
from benchbench.report.tables import DEFAULT_METRICS, make_table

REPO = Path(__file__).resolve().parents[1]
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
BROWSER = next(filter(None, map(shutil.which, BROWSERS)), None)
needs_browser = pytest.mark.skipif(BROWSER is None, reason="no headless Chromium installed "
                                   "(apt-get install --no-install-recommends chromium; .ci/run installs it)")


class Page(HTMLParser):
    """What the tests read from a page: <body>'s attributes, its tables' header columns and body rows (cells,
    links, the row's attributes), section headings, links and images."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.body: dict[str, str | None] = {}
        self.tables: list[list[str | None]] = []
        """The header columns of each table."""
        self.rows: list[list[dict[str, str]]] = []
        self.row_tables: list[int] = []
        self.row_attributes: list[dict[str, str]] = []
        self.row_links: list[list[str]] = []
        self.headings: list[str] = []
        self.links: list[str] = []
        self.images: list[str] = []
        self.scripts: list[dict[str, str | None]] = []
        self._in_body = False
        self._in_heading = False
        self._cell: dict[str, str] | None = None
        self.feed(text)

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        named = dict(attrs)
        if tag == "body":
            self.body = named
        elif tag == "table":
            self.tables.append([])
        elif tag == "th":
            self.tables[-1].append(named.get("data-column"))
        elif tag == "tbody":
            self._in_body = True
        elif tag == "tr" and self._in_body:
            self.rows.append([])
            self.row_tables.append(len(self.tables) - 1)
            self.row_attributes.append({k: v or "" for k, v in named.items()})
            self.row_links.append([])
        elif tag == "td" and self._in_body:
            self._cell = {k: v or "" for k, v in named.items()} | {"text": ""}
            self.rows[-1].append(self._cell)
        elif tag == "h2":
            self._in_heading = True
            self.headings.append("")
        elif tag == "script":
            self.scripts.append(named)
        if "href" in named:
            self.links.append(named["href"])
            if self._in_body:
                self.row_links[-1].append(named["href"])
        if "src" in named:
            self.links.append(named["src"])
            self.images.append(named["src"])

    def handle_endtag(self, tag: str) -> None:
        if tag == "tbody":
            self._in_body = False
        elif tag == "td":
            self._cell = None
        elif tag == "h2":
            self._in_heading = False

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell["text"] += data
        if self._in_heading:
            self.headings[-1] += data

    def column(self, name: str) -> list[dict[str, str]]:
        """The cells of one column, top to bottom, in every table that has it."""
        return [row[self.tables[t].index(name)] for row, t in zip(self.rows, self.row_tables)
                if name in self.tables[t]]

    def table_columns(self, name: str) -> list[list[dict[str, str]]]:
        """The cells of one column per table that has it, top to bottom."""
        return [[row[self.tables[t].index(name)] for row, rt in zip(self.rows, self.row_tables) if rt == t]
                for t in range(len(self.tables)) if name in self.tables[t]]


def browse(page: Path, fragment: str = "", *options: str) -> str:
    """Headless Chromium's output for the page opened at the given #fragment, after its script ran."""
    with tempfile.TemporaryDirectory() as profile:
        result = subprocess.run([BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                                 "--virtual-time-budget=5000", f"--user-data-dir={profile}", *options,
                                 page.as_uri() + fragment], capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


def dump(page: Path, fragment: str = "", width: int = 1400, height: int = 900) -> Page:
    """The page's DOM after its script ran in a window of the given size."""
    return Page(browse(page, fragment, f"--window-size={width},{height}", "--dump-dom"))


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The page of the reference records and their folder: one record's run folder lies where its relative path
    says, one's where its absolute path said before the folder was moved, and the others' nowhere."""
    root = tmp_path_factory.mktemp("html") / "results"
    records = root / "records"
    shutil.copytree(REPO / "results" / "records", records)
    for k, path in enumerate(sorted(records.glob("*.json"))[:2]):
        record = read_record(path)
        written = Path(record.artifacts["run_dir"])
        assert not written.is_absolute()  # committed records name no folder of the machine they ran on
        if k == 1:
            record.artifacts["run_dir"] = str(Path("/nowhere/results", written))
            write_record(path, record)
        (root / written).mkdir(parents=True)
    assert main([str(root), "--html", "--out", str(root / "report")]) == 0
    return root / "report" / "table.html", records


def reference_table(records: Path) -> pd.DataFrame:
    """The report's default table of the records."""
    return make_table(load_records([records]), None, list(DEFAULT_METRICS))


def test_the_page_is_self_contained_and_links_every_record(report: tuple[Path, Path]) -> None:
    page_path, records = report
    page = Page(page_path.read_text())
    assert page.scripts == [{}]  # the script is inlined, none is fetched
    assert "<link" not in page_path.read_text()  # and so is the style
    for link in page.links:
        assert not link.startswith(("http:", "https:", "//")), link
        assert (page_path.parent / unquote(link.split("#")[0])).exists(), link
    assert len(page.rows) == len(reference_table(records))
    n = [int(cell["text"]) for cell in page.column("n")]
    assert [sum(link.endswith(".json") for link in row) for row in page.row_links] == n
    linked = sorted(Path(unquote(link)).stem for row in page.row_links for link in row if link.endswith(".json"))
    assert linked == sorted(read_record(p).key for p in records.glob("*.json") if read_record(p).status == "ok")
    runs = [link for row in page.row_links for link in row if link.startswith("../runs/")]
    assert len(runs) == 2 and all(run.endswith("/") for run in runs)  # the two run folders beside the records


def test_rows_are_set_one_table_per_data_with_only_the_keys_that_vary_in_it(report: tuple[Path, Path]) -> None:
    page_path, records = report
    page = Page(page_path.read_text())
    table = reference_table(records)
    data = table.index.to_frame(index=False)[["dataset", "dataset.swing_shifts", "corruption"]].astype(str)
    assert len(page.tables) == len(page.headings) == len(data.drop_duplicates())
    assert "dataset=synthetic_stills, dataset.swing_shifts=7, corruption=none, tracker=none (5 rows)" in page.headings
    for columns, heading in zip(page.tables, page.headings):
        keys = columns[0].split(", ")  # the one key column, first: the pipeline's axes that vary in the data
        assert keys[0] == "detector" and set(keys) <= {"detector", "refiner", "tracker"}, heading
        assert not {"dataset", "corruption", "tracker"} & set(columns), heading
        assert "bin_0_1.P_w" in columns and "disp_gain.raw" in columns
    sequences = page.tables[page.headings.index(next(h for h in page.headings if "synthetic_sequences" in h))]
    stills = page.tables[page.headings.index(next(h for h in page.headings if "corruption=mixed" in h))]
    assert "implausible_rate" in sequences and "implausible_rate" not in stills  # stills have none: not shown


def test_a_row_of_several_seeds_links_each_of_its_records(tmp_path: Path) -> None:
    for seed in (0, 1):
        write_record(record_path(tmp_path, f"seed{seed}"), RunRecord(
            key=f"seed{seed}", status="ok", axes={"detector": "a", "tracker": "none", "corruption": "none"},
            config={"seed": seed}, metrics={"bin_0_1.P_w": 0.5 + seed / 10}))
    assert main([str(tmp_path), "--html", "--no-figures"]) == 0
    page = Page((tmp_path / "report" / "table.html").read_text())
    assert len(page.rows) == 1 and page.column("n")[0]["text"] == "2"
    assert page.column("corruption, detector, tracker")[0]["text"] == "none, a, none"  # the one row's keys
    assert page.row_links == [["../records/seed0.json", "../records/seed1.json"]]


@needs_browser
def test_the_browser_shows_one_row_per_group_and_every_image(report: tuple[Path, Path]) -> None:
    page_path, records = report
    page = dump(page_path)
    assert page.body.get("data-ready") == "1"  # the script ran to its end
    assert page.body.get("data-broken-images") == "0" and len(page.images) == 3
    assert len(page.rows) == len(reference_table(records))


@needs_browser
def test_the_first_screen_at_1400_px_shows_the_headline_numbers(report: tuple[Path, Path], tmp_path: Path) -> None:
    page_path, _ = report
    shown = dump(page_path).body.get("data-first-screen", "").split(",")
    headline = ["bin_0_1.P_w", "bin_0_1.P_r1", "bin_0_1.mean3", "bin_gt_20.mean3", "disp_rmse_mm.raw", "disp_gain.raw"]
    assert shown[0] in ("detector", "detector, tracker") and set(headline) <= set(shown), shown
    narrow = dump(page_path, width=700).body.get("data-first-screen", "").split(",")
    assert "disp_gain.raw" not in narrow  # the check sees what a window leaves out
    screenshot = tmp_path / "first_screen.png"
    browse(page_path, "", "--window-size=1400,900", f"--screenshot={screenshot}")
    with Image.open(screenshot) as image:
        assert image.size == (1400, 900)
        ink = (np.asarray(image.convert("L")) < 128).mean(axis=0)
    assert (ink[:700] > 0).mean() > 0.5 and (ink[700:] > 0).mean() > 0.5  # numbers across the whole width


@needs_browser
def test_the_key_column_stays_in_view_when_the_table_scrolls(report: tuple[Path, Path]) -> None:
    page_path, _ = report
    html = page_path.read_text()
    assert "th.key, td.key { position: sticky; left: 0;" in html
    page = dump(page_path, width=700)
    assert all(row[0].get("class") == "key" for row in page.rows)


@needs_browser
def test_a_sort_hash_orders_the_rows_missing_values_last(report: tuple[Path, Path]) -> None:
    page_path, _ = report
    column = "latency_ms.p50"  # measured where the weights ship: the reference baselines have none

    def values(fragment: str) -> list[list[float | None]]:
        return [[float(c["data-value"]) if c["data-value"] else None for c in cells]
                for cells in dump(page_path, fragment).table_columns(column)]

    unsorted = values("")
    assert any(None in table for table in unsorted)
    for direction, reverse in (("desc", True), ("asc", False)):
        ordered = values(f"#sort={column}&dir={direction}")
        for before, after in zip(unsorted, ordered):  # each table sorted on its own
            present = [v for v in before if v is not None]
            assert after == sorted(present, reverse=reverse) + [None] * (len(before) - len(present))
        assert ordered != unsorted


@needs_browser
def test_a_filter_hash_keeps_only_the_matching_rows(report: tuple[Path, Path]) -> None:
    page_path, records = report
    table = reference_table(records)
    trackers = list(table.index.get_level_values("tracker"))
    position = str(list(table.index.names).index("tracker"))
    page = dump(page_path, "#tracker=none&sort=n")
    assert [row[f"data-k{position}"] for row in page.row_attributes] == ["none"] * trackers.count("none")
    assert 0 < trackers.count("none") < len(trackers)


@needs_browser
def test_an_image_that_fails_to_load_is_counted(report: tuple[Path, Path], tmp_path: Path) -> None:
    page_path, _ = report
    copy = tmp_path / "report"
    shutil.copytree(page_path.parent, copy)
    (copy / "bins_P_r1.svg").unlink()
    page = dump(copy / page_path.name)
    assert page.body.get("data-ready") == "1" and page.body.get("data-broken-images") == "1"
