"""The report's HTML page: self-contained, one row per group, sorted and filtered by its URL hash in a real browser."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

import pytest

from benchbench.report.tables import DEFAULT_METRICS, load_records, main, make_table
from benchbench.run.records import read_record, record_path, write_record

REPO = Path(__file__).resolve().parents[1]
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
BROWSER = next(filter(None, map(shutil.which, BROWSERS)), None)
needs_browser = pytest.mark.skipif(BROWSER is None, reason="no headless Chromium installed "
                                   "(apt-get install --no-install-recommends chromium; .ci/run installs it)")


class Page(HTMLParser):
    """What the tests read from a page: <body>'s attributes, header columns, body rows' cells and links, images."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.body: dict[str, str | None] = {}
        self.columns: list[str | None] = []
        self.rows: list[list[dict[str, str]]] = []
        self.row_links: list[list[str]] = []
        self.links: list[str] = []
        self.images: list[str] = []
        self.scripts: list[dict[str, str | None]] = []
        self._in_body = False
        self._cell: dict[str, str] | None = None
        self.feed(text)

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        named = dict(attrs)
        if tag == "body":
            self.body = named
        elif tag == "th":
            self.columns.append(named.get("data-column"))
        elif tag == "tbody":
            self._in_body = True
        elif tag == "tr" and self._in_body:
            self.rows.append([])
            self.row_links.append([])
        elif tag == "td" and self._in_body:
            self._cell = {k: v or "" for k, v in named.items()} | {"text": ""}
            self.rows[-1].append(self._cell)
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

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell["text"] += data

    def column(self, name: str) -> list[dict[str, str]]:
        """The cells of one column, top to bottom."""
        k = self.columns.index(name)
        return [row[k] for row in self.rows]


def dump(page: Path, fragment: str = "") -> Page:
    """The page's DOM after its script ran in headless Chromium, opened at the given #fragment."""
    with tempfile.TemporaryDirectory() as profile:
        result = subprocess.run([BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=5000",
                                 f"--user-data-dir={profile}", "--dump-dom", page.as_uri() + fragment],
                                capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr[-2000:]
    return Page(result.stdout)


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The page of the reference records and their folder, as if moved from where they ran; one has its run folder."""
    root = tmp_path_factory.mktemp("html") / "results"
    records = root / "records"
    shutil.copytree(REPO / "results" / "records", records)
    for k, path in enumerate(sorted(records.glob("*.json"))):
        record = read_record(path)
        parts = Path(record["artifacts"]["run_dir"]).parts
        tail = parts[parts.index("runs"):]
        record["artifacts"]["run_dir"] = str(Path("/nowhere/results", *tail))
        write_record(path, record)
        if k == 0:
            root.joinpath(*tail).mkdir(parents=True)
    assert main([str(root), "--html", "--out", str(root / "report")]) == 0
    return root / "report" / "table.html", records


def test_the_page_is_self_contained_and_links_every_record(report: tuple[Path, Path]) -> None:
    page_path, records = report
    page = Page(page_path.read_text())
    assert page.scripts == [{}]  # the script is inlined, none is fetched
    assert "<link" not in page_path.read_text()  # and so is the style
    for link in page.links:
        assert not link.startswith(("http:", "https:", "//")), link
        assert (page_path.parent / unquote(link.split("#")[0])).exists(), link
    table = make_table(load_records([records]), None, list(DEFAULT_METRICS))
    assert len(page.rows) == len(table)
    n = [int(cell["text"]) for cell in page.column("n")]
    assert [sum(link.endswith(".json") for link in row) for row in page.row_links] == n
    linked = sorted(Path(unquote(link)).stem for row in page.row_links for link in row if link.endswith(".json"))
    assert linked == sorted(read_record(p)["key"] for p in records.glob("*.json") if read_record(p)["status"] == "ok")
    runs = [link for row in page.row_links for link in row if link.startswith("../runs/")]
    assert len(runs) == 1 and runs[0].endswith("/")  # the one run folder beside the copied records


def test_a_row_of_several_seeds_links_each_of_its_records(tmp_path: Path) -> None:
    for seed in (0, 1):
        write_record(record_path(tmp_path, f"seed{seed}"), {
            "key": f"seed{seed}", "status": "ok", "axes": {"detector": "a", "tracker": "none", "corruption": "none"},
            "config": {"seed": seed}, "metrics": {"bin_0_1.P_w": 0.5 + seed / 10}})
    assert main([str(tmp_path), "--html", "--no-figures"]) == 0
    page = Page((tmp_path / "report" / "table.html").read_text())
    assert len(page.rows) == 1 and page.column("n")[0]["text"] == "2"
    assert page.row_links == [["../records/seed0.json", "../records/seed1.json"]]


@needs_browser
def test_the_browser_shows_one_row_per_group_and_every_image(report: tuple[Path, Path]) -> None:
    page_path, records = report
    page = dump(page_path)
    assert page.body.get("data-ready") == "1"  # the script ran to its end
    assert page.body.get("data-broken-images") == "0" and len(page.images) == 3
    assert len(page.rows) == len(make_table(load_records([records]), None, list(DEFAULT_METRICS)))


@needs_browser
def test_a_sort_hash_orders_the_rows_missing_values_last(report: tuple[Path, Path]) -> None:
    page_path, _ = report
    column = "implausible_rate"  # measured on sequences only: the stills' rows have none

    def values(fragment: str) -> list[float | None]:
        return [float(c["data-value"]) if c["data-value"] else None for c in dump(page_path, fragment).column(column)]

    unsorted = values("")
    present = [v for v in unsorted if v is not None]
    missing = [None] * (len(unsorted) - len(present))
    assert len(set(present)) > 1 and missing
    for direction, reverse in (("desc", True), ("asc", False)):
        ordered = values(f"#sort={column}&dir={direction}")
        assert ordered == sorted(present, reverse=reverse) + missing
        assert ordered != unsorted


@needs_browser
def test_a_filter_hash_keeps_only_the_matching_rows(report: tuple[Path, Path]) -> None:
    page_path, records = report
    table = make_table(load_records([records]), None, list(DEFAULT_METRICS))
    trackers = list(table.index.get_level_values("tracker"))
    page = dump(page_path, "#tracker=none&sort=n")
    assert [c["data-key"] for c in page.column("tracker")] == ["none"] * trackers.count("none")
    assert 0 < trackers.count("none") < len(trackers)


@needs_browser
def test_an_image_that_fails_to_load_is_counted(report: tuple[Path, Path], tmp_path: Path) -> None:
    page_path, _ = report
    copy = tmp_path / "report"
    shutil.copytree(page_path.parent, copy)
    (copy / "bins_P_r1.svg").unlink()
    page = dump(copy / page_path.name)
    assert page.body.get("data-ready") == "1" and page.body.get("data-broken-images") == "1"
