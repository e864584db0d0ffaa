"""Checks of a figure written by benchbench.visual.figures: PDF, SVG with its labels as text, and a 300 dpi PNG."""

from __future__ import annotations

import html
from pathlib import Path

import pytest
from PIL import Image


def assert_figure_files(stem: Path, labels: list[str]) -> None:
    """<stem>.pdf is a PDF, <stem>.svg an SVG holding every label as text, <stem>.png a 300 dpi PNG."""
    assert stem.with_suffix(".pdf").read_bytes()[:5] == b"%PDF-"
    svg = html.unescape(stem.with_suffix(".svg").read_text())
    assert "<svg" in svg
    for label in labels:
        assert label in svg, label
    with Image.open(stem.with_suffix(".png")) as png:
        assert png.format == "PNG"
        assert png.info["dpi"] == pytest.approx((300, 300), abs=0.5)
