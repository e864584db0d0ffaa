"""Every figure written once as vector PDF and SVG for papers and a 300 dpi PNG for viewing."""

from __future__ import annotations

from pathlib import Path

import matplotlib
from matplotlib.figure import Figure

FORMATS: tuple[str, ...] = ("pdf", "svg", "png")
PNG_DPI = 300
VECTOR_FONTS = {
    # journals refuse the Type 3 fonts matplotlib embeds by default; SVG text stays editable text
    "pdf.fonttype": 42,
    "svg.fonttype": "none",
}


def save_figure(figure: Figure, path: str | Path) -> list[Path]:
    """The figure as <path>.pdf, .svg and .png (whatever suffix path has); returns the three paths."""
    stem = Path(path).with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = [stem.with_suffix(f".{suffix}") for suffix in FORMATS]
    with matplotlib.rc_context(VECTOR_FONTS):
        for target in written:
            figure.savefig(target, dpi=PNG_DPI, bbox_inches="tight")
    return written
