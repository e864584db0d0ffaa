"""Checks of the values the readers take from label, ground-truth and meta files.

Each check returns None for a good value and otherwise one phrase saying what was expected,
which the reader puts in the Problem of the file. JSON booleans are ints to Python and "12" in
a JSON file is a string: neither counts as a number here.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from benchbench.core.ranges import is_finite_number

COORDINATE_MARGIN_PX = 0.5
"""How far beyond the outermost pixel centres (0 and W-1) a point may lie: to the image's own
edge, as pixel centres sit at integer coordinates and the image covers [-0.5, W-0.5]."""


NAME_PATTERN = re.compile(r"[^\x00-\x1f\x7f/\\.=+\-@][^\x00-\x1f\x7f/\\]{0,99}")
"""A sequence name: it names files of the run folder (<name>.mp4) and cells of predictions.csv, so it has no
path separator or control character, no leading dot (.., hidden files) and no leading =, +, - or @ (a
spreadsheet formula)."""


def name_problem(value: Any, key: str) -> str | None:
    """None for a plain name (NAME_PATTERN), else what `key` must be."""
    if isinstance(value, str) and NAME_PATTERN.fullmatch(value):
        return None
    return (f"{key} must be a name of at most 100 characters without '/', '\\' or control characters, not "
            f"starting with '.', '=', '+', '-' or '@', got {value!r}")


def positive_problem(value: Any, key: str) -> str | None:
    """None for a finite number > 0, else what `key` must be."""
    if is_finite_number(value) and value > 0:
        return None
    return f"{key} must be a finite number > 0, got {value!r}"


def box_problem(value: Any, key: str = "roi_box") -> str | None:
    """None for [x, y, w, h] of finite numbers with w, h > 0, else what `key` must be."""
    if (isinstance(value, (list, tuple)) and len(value) == 4 and all(is_finite_number(v) for v in value)
            and value[2] > 0 and value[3] > 0):
        return None
    return f"{key} must be [x, y, w, h] of finite numbers with w, h > 0, got {value!r}"


def box_outside_problem(box: Any, width: int, height: int, key: str = "roi_box") -> str | None:
    """None for no box or a box (checked by box_problem) inside a width×height frame, else what `key` must be."""
    if not box:
        return None
    x, y, w, h = box
    if x >= 0 and y >= 0 and x + w <= width and y + h <= height:
        return None
    return f"{key} {list(box)!r} lies outside the {width}×{height} frame; expected x, y >= 0, x + w <= {width} and y + h <= {height}"


def outside_problem(points: np.ndarray, width: int, height: int) -> str | None:
    """None where every (x, y) is finite and inside a width×height image (within COORDINATE_MARGIN_PX), else which are not."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    low = -COORDINATE_MARGIN_PX
    high = np.array([width - 1, height - 1]) + COORDINATE_MARGIN_PX
    bad = ~(np.isfinite(points).all(axis=1) & (points >= low).all(axis=1) & (points <= high).all(axis=1))
    if not bad.any():
        return None
    shown = ", ".join(f"({x:g}, {y:g})" for x, y in points[bad][:3])
    return (f"{int(bad.sum())} point(s) not finite or outside the {width}×{height} image "
            f"(x in [{low:g}, {high[0]:g}], y in [{low:g}, {high[1]:g}]): {shown}")
