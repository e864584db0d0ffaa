"""Data files that would be read into wrong numbers are refused, each naming its file: time stamps that stand
still, go back or jump; labels naming only some points; an image declaring gigapixels; two images of one label."""

from __future__ import annotations

import json
import shutil
import struct
import time
import zlib
from pathlib import Path

import cv2
import pytest

from benchbench.data.sequence_layout import GT
from support.inprocess import run_once
from support.sequence_folders import write_sequence


def png_declaring(width: int, height: int) -> bytes:
    """A small PNG file whose header declares width×height RGB pixels."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b"\x00" * 4096))
            + chunk(b"IEND", b""))


def test_bad_labelme_files_fail_the_run_naming_each(labelme_root: Path, tmp_path: Path) -> None:
    root = shutil.copytree(labelme_root, tmp_path / "labelme")
    images, labels = root / "images" / "test256", root / "labels" / "test256"
    # one label, two images
    cv2.imwrite(str(images / "img_000.jpg"), cv2.imread(str(images / "img_000.png")))
    # labels naming P_r1 and P_w but not the third point: shape order would swap P_w and P_r1
    doc = json.loads((labels / "img_001.json").read_text())
    for shape, label in zip(doc["shapes"], ["P_r1", "P_w", "foo"]):
        shape["label"] = label
    (labels / "img_001.json").write_text(json.dumps(doc))
    # a few bytes declaring 32000×32000 pixels
    (images / "img_002.png").write_bytes(png_declaring(32000, 32000))
    start = time.perf_counter()
    record = run_once(tmp_path / "results", "dataset=labelme", f"dataset.root={root}", "dataset.split=test",
                      "detector=template_line", "tracker=none")
    assert time.perf_counter() - start < 60  # not decoded: that took minutes and gigabytes
    assert record.status == "failed"
    error = record.error
    assert f"{images / 'img_000.jpg'}: images img_000.jpg, img_000.png share the stem 'img_000'" in error, error
    assert f"{labels / 'img_001.json'}: shape labels ['P_r1', 'P_w', 'foo'] name some of P_w, P_r1, P_r2 but not all" in error
    assert f"{images / 'img_002.png'}: declares " in error and "benchbench decodes images of at most 50000000" in error


@pytest.mark.parametrize("times, said", [
    ([0.0, 0.04, 0.04], "frame 2 has 0.04 after 0.04"),
    ([0.0, 0.04, 0.02], "frame 2 has 0.02 after 0.04"),
    ([0.0, 0.04, 1000.0], "frame 2 has 1000.0 after 0.04"),
])
def test_time_stamps_that_stand_still_go_back_or_jump_name_gt_csv(tmp_path: Path, times: list[float], said: str) -> None:
    folder = write_sequence(tmp_path / "data" / "seq_a")
    rows = [f"{k},{t!r},70,160,120,160,180,160" for k, t in enumerate(times)]
    (folder / GT).write_text("frame,time_s,x_w,y_w,x_r1,y_r1,x_r2,y_r2\n" + "\n".join(rows) + "\n")
    record = run_once(tmp_path / "results", "dataset=labelled_sequences", f"dataset.root={tmp_path / 'data'}",
                      "detector=template_line", "tracker=none")
    assert record.status == "failed"
    assert f"{folder / GT}: time_s must increase by more than 0 and at most 10 frames (0.4 s at 25 fps) per row; " \
           f"{said}" in record.error, record.error
