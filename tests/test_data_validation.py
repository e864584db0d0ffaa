"""The readers validate values, not just parse them: every bad file of a folder is one line of one report,
naming the file and what was expected, never a traceback."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from benchbench.core.config import build_plugin
from benchbench.core.problems import BadInputError
from benchbench.data.labelme import scan_split, split_dirs
from benchbench.data.sequence_layout import FRAMES_DIR, GT, META, scan_sequences
from benchbench.data.values import COORDINATE_MARGIN_PX
from benchbench.data.video import VideoWriter
from support.images import write_labelme_folder


def reasons_of(caught: pytest.ExceptionInfo[BadInputError], root: Path) -> dict[str, str]:
    """{file relative to root: reason} of a BadInputError."""
    return {p.path.relative_to(root).as_posix(): p.reason for p in caught.value.problems}


def set_point(label: Path, x: object) -> None:
    """Replace the x of the first point shape of a LabelMe JSON (any JSON value)."""
    doc = json.loads(label.read_text())
    doc["shapes"][0]["points"][0][0] = x
    label.write_text(json.dumps(doc))


def test_every_bad_labelme_file_is_one_line_of_one_report(tmp_path: Path) -> None:
    root = write_labelme_folder(tmp_path / "labelme")
    images, labels = split_dirs(root, "test")
    set_point(labels / "img_000.json", True)
    set_point(labels / "img_001.json", "70")
    set_point(labels / "img_002.json", 1e9)
    set_point(labels / "img_003.json", 255.5 + 0.1)  # just beyond the image's right edge (255 + margin)
    (labels / "img_004.json").write_text(json.dumps([1, 2, 3]))
    (labels / "img_005.json").write_bytes(b"\xff\xfe\x00binary\x9c")
    train_images, train_labels = split_dirs(root, "train")
    deep = (np.arange(256 * 256 * 3, dtype=np.uint16).reshape(256, 256, 3) % 4096)  # 12-bit data in 16 bits
    cv2.imwrite(str(train_images / "img_000.png"), deep)
    doc = json.loads((train_labels / "img_001.json").read_text())
    doc["benchbench"] = {"mm_per_px": float("inf")}
    (train_labels / "img_001.json").write_text(json.dumps(doc))
    (train_labels / "img_002.json").write_text(json.dumps({**doc, "benchbench": "0.78"}))
    with pytest.raises(BadInputError) as caught:
        scan_split(root, "test")
    reasons = reasons_of(caught, root)
    assert set(reasons) == {f"labels/test256/img_00{k}.json" for k in range(6)}
    assert "pair of numbers" in reasons["labels/test256/img_000.json"] and "True" in reasons["labels/test256/img_000.json"]
    assert "pair of numbers" in reasons["labels/test256/img_001.json"] and "'70'" in reasons["labels/test256/img_001.json"]
    assert "outside the 256×256 image" in reasons["labels/test256/img_002.json"]
    assert "x in [-0.5, 255.5]" in reasons["labels/test256/img_003.json"]
    assert "shapes" in reasons["labels/test256/img_004.json"]
    assert "UTF-8 JSON" in reasons["labels/test256/img_005.json"]
    with pytest.raises(BadInputError) as caught:
        scan_split(root, "train")
    reasons = reasons_of(caught, root)
    assert set(reasons) == {"images/train256/img_000.png", "labels/train256/img_001.json", "labels/train256/img_002.json"}
    assert "uint16" in reasons["images/train256/img_000.png"] and "8-bit" in reasons["images/train256/img_000.png"]
    assert "mm_per_px must be a finite number > 0, got inf" in reasons["labels/train256/img_001.json"]
    assert "'benchbench' must be a JSON object" in reasons["labels/train256/img_002.json"]
    assert all("\n" not in reason for reason in reasons.values())


def test_a_point_on_the_image_edge_is_inside_the_margin(tmp_path: Path) -> None:
    root = write_labelme_folder(tmp_path / "labelme")
    set_point(split_dirs(root, "test")[1] / "img_000.json", 255 + COORDINATE_MARGIN_PX)
    assert len(scan_split(root, "test")) == 6


def write_sequence(folder: Path, frames: int = 4, size: tuple[int, int] = (160, 120)) -> Path:
    """A sequence folder with PNG frames, gt.csv and meta.json, all valid."""
    width, height = size
    (folder / FRAMES_DIR).mkdir(parents=True)
    rows = ["frame,x_w,y_w,x_r1,y_r1,x_r2,y_r2"]
    for k in range(frames):
        cv2.imwrite(str(folder / FRAMES_DIR / f"{k:06d}.png"), np.full((height, width, 3), 30 * k, np.uint8))
        rows.append(f"{k},40,60,80,60,{width - 1},{height - 1}")
    (folder / GT).write_text("\n".join(rows) + "\n")
    (folder / META).write_text(json.dumps({"fps": 25, "mm_per_px": 0.5}))
    return folder


def test_every_bad_sequence_value_is_one_line_of_one_report(tmp_path: Path) -> None:
    for name in ("good", "gap", "repeat", "far", "infinite_scale", "bool_fps", "list_meta", "latin1_gt", "deep"):
        write_sequence(tmp_path / name)
    (tmp_path / "gap" / FRAMES_DIR / "000001.png").rename(tmp_path / "gap" / FRAMES_DIR / "000004.png")
    (tmp_path / "repeat" / FRAMES_DIR / "000003.png").rename(tmp_path / "repeat" / FRAMES_DIR / "2.png")
    gt = (tmp_path / "far" / GT).read_text().replace("2,40,60", "2,1e9,60")
    (tmp_path / "far" / GT).write_text(gt)
    (tmp_path / "infinite_scale" / META).write_text('{"fps": 25, "mm_per_px": Infinity}')
    (tmp_path / "bool_fps" / META).write_text('{"fps": true, "mm_per_px": 0.5}')
    (tmp_path / "list_meta" / META).write_text('[25, 0.5]')
    (tmp_path / "latin1_gt" / GT).write_bytes("frame,x_w,y_w,x_r1,y_r1,x_r2,y_r2,note\n0,1,1,1,1,1,1,é\n".encode("latin-1"))
    cv2.imwrite(str(tmp_path / "deep" / FRAMES_DIR / "000000.png"), np.full((120, 160, 3), 4000, np.uint16))
    with pytest.raises(BadInputError) as caught:
        scan_sequences(tmp_path)
    reasons = reasons_of(caught, tmp_path)
    assert set(reasons) == {"gap/frames/000002.png", "repeat/frames/2.png", "far/gt.csv", "infinite_scale/meta.json", "bool_fps/meta.json",
                            "list_meta/meta.json", "latin1_gt/gt.csv", "deep/frames/000000.png"}
    assert "frame 1 is missing before it" in reasons["gap/frames/000002.png"]
    assert "it repeats frame 2" in reasons["repeat/frames/2.png"]
    assert "outside the 160×120 image" in reasons["far/gt.csv"] and "1e+09" in reasons["far/gt.csv"]
    assert "mm_per_px must be a finite number > 0, got inf" in reasons["infinite_scale/meta.json"]
    assert "fps must be a finite number > 0, got True" in reasons["bool_fps/meta.json"]
    assert "JSON object" in reasons["list_meta/meta.json"]
    assert "UTF-8 CSV" in reasons["latin1_gt/gt.csv"]
    assert "uint16" in reasons["deep/frames/000000.png"]
    # the good folder reads, frames in number order
    [record] = scan_sequences(tmp_path, "good")
    assert [p.name for p in record.frame_files] == [f"{k:06d}.png" for k in range(4)]


def test_an_empty_root_does_not_scan_the_working_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write_sequence(tmp_path / "here")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(BadInputError, match=r"dataset.root is empty"):
        build_plugin("dataset", {"name": "labelled_sequences", "root": ""})


def test_video_scale_and_rate_must_be_finite_and_positive(tmp_path: Path) -> None:
    writer = VideoWriter(tmp_path / "run.avi", 25.0, (64, 48))
    for _ in range(3):
        writer.write(np.zeros((48, 64, 3), np.uint8))
    writer.close()
    (tmp_path / "run.json").write_text('{"mm_per_px": Infinity, "fps": -5, "roi_box": [0, 0, true, 8]}')
    with pytest.raises(BadInputError) as caught:
        build_plugin("dataset", {"name": "video", "path": str(tmp_path / "run.avi"), "meta": str(tmp_path / "run.json")})
    reasons = [p.reason for p in caught.value.problems]
    assert len(reasons) == 3 and all(p.path.name == "run.json" for p in caught.value.problems)
    assert any("mm_per_px must be a finite number > 0" in r for r in reasons)
    assert any("fps (or 0: the file's own) must be a finite number > 0, got -5" in r for r in reasons)
    assert any("roi_box must be [x, y, w, h]" in r for r in reasons)
