"""Generated label, ground-truth and meta files thrown at the readers: each either reads into valid
values (finite coordinates inside the image, finite positive mm_per_px and fps) or raises the
readers' own BadInputError naming the file, never any other exception."""

from __future__ import annotations

import csv
import io
import json
import math
import tempfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from hypothesis import event
from hypothesis import strategies as st

from benchbench.core.config import build_plugin
from benchbench.core.keypoints import POINT_NAMES
from benchbench.core.problems import BadInputError
from benchbench.data.labelme import scan_split, split_dirs
from benchbench.data.sequence_layout import FRAMES_DIR, GT, META, POINT_COLUMNS, scan_sequences
from benchbench.data.values import COORDINATE_MARGIN_PX, name_problem
from support.fuzzing import depths, fuzz

SIZE = 32
"""Width and height of every generated image."""

# numbers a reader must take, and ones it must refuse
good_coordinate = st.floats(min_value=0, max_value=SIZE - 1, allow_nan=False)
bad_number = st.sampled_from([
    float("nan"), float("inf"), -float("inf"), 1e9, -1e9, 1e308, 10 ** 400, -(10 ** 400), 0, -1, -0.0, 1e-320,
    True, False, None, "12", "", "nan", [], {}, [1, 2],
])
json_scalar = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=8))
json_value = st.recursive(json_scalar, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)), max_leaves=10)
number = st.one_of(good_coordinate, good_coordinate, bad_number, json_value)
scale = st.one_of(st.floats(min_value=0.01, max_value=10), st.floats(min_value=0.01, max_value=10), bad_number, json_value)


def encoded(doc: Any, mangle: str) -> bytes:
    """A JSON document as file bytes: plain UTF-8, Latin-1 (not UTF-8 past ASCII), cut short, or with stray bytes."""
    text = json.dumps(doc)
    if mangle == "latin1":
        return (text[:-1] + ' , "\u00e9\u00ff": 1' + text[-1:]).encode("latin-1", "replace")
    if mangle == "cut":
        return text[: len(text) // 2].encode()
    if mangle == "stray":
        return b"\xff\xfe" + text.encode() + b"\x9c\x00"
    return text.encode()


mangling = st.sampled_from(["none", "none", "none", "none", "latin1", "cut", "stray"])
deep = st.integers(min_value=1, max_value=4).map(lambda k: "[" * (10 ** k) + "]" * (10 ** k))


@st.composite
def labelme_file(draw: st.DrawFn) -> bytes:
    """One LabelMe JSON file: mostly near-valid documents with some fields broken, else random bytes or text."""
    kind = draw(st.sampled_from(["doc"] * 8 + ["bytes", "text", "value", "deep"]))
    if kind == "bytes":
        return draw(st.binary(max_size=64))
    if kind == "text":
        return draw(st.text(max_size=64)).encode("utf-8", "surrogatepass")
    if kind == "value":
        return json.dumps(draw(json_value)).encode()
    if kind == "deep":
        return draw(deep).encode()
    if draw(st.integers(0, 2)) == 0:  # a valid document: the readers must take it
        points = draw(st.lists(st.tuples(good_coordinate, good_coordinate), min_size=3, max_size=3))
        named = draw(st.booleans())
        shapes = [{"label": POINT_NAMES[k] if named else "pt", "points": [list(p)]} for k, p in enumerate(points)]
        extra = {"mm_per_px": draw(st.floats(min_value=0.01, max_value=10))} if draw(st.booleans()) else None
        return json.dumps({"shapes": shapes, **({"benchbench": extra} if extra else {})}).encode()
    count = draw(st.sampled_from([3, 3, 3, 0, 2, 4]))
    labels = draw(st.sampled_from(["names", "none", "random"]))
    shapes: list[Any] = []
    for k in range(count):
        shape: dict[str, Any] = {"points": [[draw(number), draw(number)]], "shape_type": "point"}
        if labels == "names":
            shape["label"] = POINT_NAMES[k % 3]
        elif labels == "random":
            shape["label"] = draw(json_value)
        if draw(st.integers(0, 9)) == 0:
            shape["points"] = draw(json_value)
        shapes.append(shape if draw(st.integers(0, 19)) else draw(json_value))
    doc: dict[str, Any] = {"version": "5.2.1", "shapes": shapes, "imageWidth": SIZE, "imageHeight": SIZE}
    if draw(st.booleans()):
        extra: Any = {"mm_per_px": draw(scale)}
        if draw(st.booleans()):
            extra["roi_box"] = draw(st.one_of(st.lists(number, min_size=4, max_size=4), json_value))
        doc["benchbench"] = extra if draw(st.integers(0, 9)) else draw(json_value)
    if draw(st.integers(0, 9)) == 0:
        del doc["shapes"]
    return encoded(doc, draw(mangling))


def write_png(path: Path) -> None:
    """A real SIZE×SIZE 8-bit PNG."""
    path.parent.mkdir(parents=True, exist_ok=True)
    image = (np.arange(SIZE * SIZE * 3, dtype=np.uint32).reshape(SIZE, SIZE, 3) % 251).astype(np.uint8)
    assert cv2.imwrite(str(path), image)


def assert_valid_points(points: np.ndarray) -> None:
    """Finite and inside the SIZE×SIZE image (within the readers' stated margin)."""
    points = np.asarray(points, dtype=np.float64)
    assert points.shape[-2:] == (3, 2)
    assert np.isfinite(points).all()
    assert (points >= -COORDINATE_MARGIN_PX).all() and (points <= SIZE - 1 + COORDINATE_MARGIN_PX).all()


def assert_positive(value: Any) -> None:
    assert math.isfinite(float(value)) and float(value) > 0


def assert_names_files(error: BadInputError, root: Path) -> None:
    """The readers' own error: every problem names a path under the folder that was read."""
    assert error.problems
    for problem in error.problems:
        assert isinstance(problem.path, Path)
        assert str(problem.path).startswith(str(root)), problem
        assert problem.reason
    str(error)


@depths(60, 1500)
def test_labelme_files_read_into_valid_values_or_raise_bad_input(examples: int) -> None:
    fuzz(examples, check_labelme_files, files=st.lists(labelme_file(), min_size=1, max_size=3))


def check_labelme_files(files: list[bytes]) -> None:
    """A LabelMe split of these label files reads into valid values or raises BadInputError naming its files."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        images, labels = split_dirs(root, "test")
        labels.mkdir(parents=True)
        for k, content in enumerate(files):
            write_png(images / f"img_{k:03d}.png")
            (labels / f"img_{k:03d}.json").write_bytes(content)
        try:
            records = scan_split(root, "test")
        except BadInputError as error:
            event("labelme: BadInputError")
            assert_names_files(error, root)
        else:
            event("labelme: read")
            assert len(records) == len(files)
            for record in records:
                assert_valid_points(record.keypoints)
                assert (record.width, record.height) == (SIZE, SIZE)
                if "mm_per_px" in record.extra:
                    assert_positive(record.extra["mm_per_px"])
        try:
            dataset = build_plugin("dataset", {"name": "labelme", "root": str(root), "split": "test"})
            samples = list(dataset)
            dataset.fingerprint()
        except BadInputError as error:
            assert_names_files(error, root)
        else:
            assert len(samples) == len(files)
            for sample in samples:
                assert_valid_points(sample.keypoints)
                assert_positive(sample.meta.mm_per_px)


cell = st.one_of(
    good_coordinate.map(repr), good_coordinate.map(lambda v: f"{v:.4f}"),
    st.sampled_from(["nan", "inf", "-inf", "1e9", "-1e9", "", " ", "True", "x", "1,5", "0x10", "9" * 400, "1e400"]),
    st.text(max_size=6),
)


@st.composite
def gt_file(draw: st.DrawFn, frames: int) -> bytes:
    """A gt.csv: its header (sometimes missing or extra columns), one row per frame (sometimes not), broken cells."""
    kind = draw(st.sampled_from(["csv"] * 8 + ["bytes", "text"]))
    if kind == "bytes":
        return draw(st.binary(max_size=64))
    if kind == "text":
        return draw(st.text(max_size=64)).encode("utf-8", "surrogatepass")
    columns = ["frame", "time_s", *POINT_COLUMNS, "corner_case"]
    if draw(st.integers(0, 1)) == 0:  # a valid ground truth
        lines = [",".join(columns)] + [
            ",".join([str(k), "", *(f"{draw(good_coordinate):.4f}" for _ in POINT_COLUMNS), ""]) for k in range(frames)]
        return ("\n".join(lines) + "\n").encode()
    if draw(st.integers(0, 9)) == 0:
        columns.remove(draw(st.sampled_from(columns)))
    rows = draw(st.sampled_from([frames, frames, frames, 0, frames + 1, max(frames - 1, 0)]))
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(columns)
    for index in range(rows):
        row: list[str] = []
        for column in columns:
            broken = draw(st.integers(0, 14)) == 0
            if column == "frame":
                row.append(draw(cell) if broken else str(index))
            elif column == "time_s":
                row.append(draw(cell) if broken else draw(st.sampled_from(["", repr(index / 25)])))
            elif column == "corner_case":
                row.append(draw(st.text(max_size=5)))
            else:
                row.append(draw(cell) if broken else f"{draw(good_coordinate):.4f}")
        if draw(st.integers(0, 19)) == 0:
            row = row[: draw(st.integers(0, len(row)))] if draw(st.booleans()) else row + ["extra"]
        writer.writerow(row)
    text = out.getvalue()
    if draw(st.integers(0, 14)) == 0:
        return b"\xff" + text.encode() + b"\x80\x9c"
    return text.encode("utf-8", "surrogatepass")


@st.composite
def meta_file(draw: st.DrawFn) -> bytes:
    """A meta.json: fps and mm_per_px (sometimes broken or missing), maybe a roi_box, else random bytes or JSON."""
    kind = draw(st.sampled_from(["doc"] * 8 + ["bytes", "value", "deep"]))
    if kind == "bytes":
        return draw(st.binary(max_size=64))
    if kind == "value":
        return json.dumps(draw(json_value)).encode()
    if kind == "deep":
        return draw(deep).encode()
    if draw(st.integers(0, 1)) == 0:  # a valid meta
        fine = st.floats(min_value=0.01, max_value=1000)
        return json.dumps({"fps": draw(fine), "mm_per_px": draw(fine), "roi_box": [0, 0, 16, 16]}).encode()
    meta: dict[str, Any] = {"fps": draw(scale), "mm_per_px": draw(scale), "name": draw(json_value)}
    for key in ("fps", "mm_per_px"):
        if draw(st.integers(0, 9)) == 0:
            del meta[key]
    if draw(st.booleans()):
        meta["roi_box"] = draw(st.one_of(
            st.lists(st.integers(0, SIZE), min_size=4, max_size=4), st.lists(number, min_size=4, max_size=4), json_value))
    return encoded(meta, draw(mangling))


@depths(60, 1500)
def test_sequence_files_read_into_valid_values_or_raise_bad_input(examples: int) -> None:
    fuzz(examples, check_sequence_files, data=st.data(), frames=st.integers(min_value=1, max_value=3))


def check_sequence_files(data: st.DataObject, frames: int) -> None:
    """A sequence folder of these gt.csv and meta.json reads into valid values or raises BadInputError naming its files."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        folder = root / "seq_a"
        for k in range(frames):
            write_png(folder / FRAMES_DIR / f"{k:06d}.png")
        (folder / GT).write_bytes(data.draw(gt_file(frames), label="gt.csv"))
        (folder / META).write_bytes(data.draw(meta_file(), label="meta.json"))
        try:
            records = scan_sequences(root)
        except BadInputError as error:
            event("sequence: BadInputError")
            assert_names_files(error, root)
        else:
            event("sequence: read")
            assert len(records) == 1 and len(records[0]) == frames
            assert_valid_points(records[0].keypoints)
            assert np.isfinite(records[0].time_s).all() and (np.diff(records[0].time_s) > 0).all()
            assert name_problem(records[0].name, "name") is None
            assert_positive(records[0].meta["fps"])
            assert_positive(records[0].meta["mm_per_px"])
        for kind in ("full", "crop"):
            try:
                dataset = build_plugin("dataset", {"name": "labelled_sequences", "root": str(root), "kind": kind})
                samples = list(dataset)
                dataset.fingerprint()
            except BadInputError as error:
                assert_names_files(error, root)
            else:
                assert len(samples) == frames
                for sample in samples:
                    assert np.isfinite(np.asarray(sample.keypoints, dtype=np.float64)).all()
                    if kind == "full":
                        assert_valid_points(sample.keypoints)
                    assert_positive(sample.meta.mm_per_px)
                    assert_positive(sample.meta.fps)
                    assert math.isfinite(sample.meta.time_s)


def test_huge_integers_and_deep_nesting_are_problems_not_tracebacks(tmp_path: Path) -> None:
    """Found by the fuzzing: an integer too large for a float (OverflowError) and JSON nested too deep (RecursionError)."""
    images, labels = split_dirs(tmp_path, "test")
    labels.mkdir(parents=True)
    huge = "1" + "0" * 400
    for stem, text in (("a", '{"shapes": [{"points": [[%s, 1]]}, {"points": [[1, 1]]}, {"points": [[2, 2]]}]}' % huge),
                       ("b", '{"shapes": [], "benchbench": {"mm_per_px": %s}}' % huge), ("c", "[" * 100000 + "]" * 100000)):
        write_png(images / f"{stem}.png")
        (labels / f"{stem}.json").write_text(text)
    with pytest.raises(BadInputError) as caught:
        scan_split(tmp_path, "test")
    assert sorted(p.path.name for p in caught.value.problems) == ["a.json", "b.json", "c.json"]
    folder = tmp_path / "seq"
    write_png(folder / FRAMES_DIR / "000000.png")
    (folder / GT).write_text("frame,x_w,y_w,x_r1,y_r1,x_r2,y_r2\n0,1,1,2,2,3,3\n")
    for text in ('{"fps": %s, "mm_per_px": 0.5}' % huge, "[" * 100000 + "]" * 100000):
        (folder / META).write_text(text)
        with pytest.raises(BadInputError) as caught:
            scan_sequences(tmp_path / "seq")
        assert [p.path.name for p in caught.value.problems] == [META]
