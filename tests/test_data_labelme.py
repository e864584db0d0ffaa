"""LabelMe layout: reading hand-built folders with real PNGs, writing, and the bad-file report."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from PIL import Image

from benchbench.core.config import build_plugin
from benchbench.data.labelme import ImageError, encode_png, read_image, scan_split, split_dirs, write_sample
from benchbench.core.problems import BadInputError


def _png(path: Path, seed: int, size: int = 256) -> np.ndarray:
    """Write a random BGR PNG with cv2 and return it as RGB."""
    rng = np.random.default_rng(seed)
    bgr = rng.integers(0, 256, (size, size, 3), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), bgr)
    return bgr[..., ::-1]


def _json(path: Path, shapes: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"version": "4.5.6", "shapes": shapes, "imagePath": path.stem + ".png"}))


def _shape(label: str, x: float, y: float) -> dict:
    return {"label": label, "points": [[x, y]], "shape_type": "point"}


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """A test split with three images: labelled by name (shuffled), by order, and by aliases."""
    images, labels = split_dirs(tmp_path, "test")
    _png(images / "a.png", 1)
    _json(labels / "a.json", [_shape("P_r2", 200, 120), _shape("P_w", 100.5, 110), _shape("P_r1", 130, 121)])
    _png(images / "b.png", 2)
    _json(labels / "b.json", [_shape("1", 90, 100), _shape("2", 120, 101), _shape("3", 190, 102)])
    _png(images / "c.png", 3)
    _json(labels / "c.json", [_shape("pr1", 20, 30), _shape("Pw", 10, 31), _shape("p-r2", 60, 32)])
    return tmp_path


def test_reads_points_by_label_else_by_order(folder: Path) -> None:
    records = scan_split(folder, "test")
    assert [r.image_path.name for r in records] == ["a.png", "b.png", "c.png"]
    np.testing.assert_array_equal(records[0].keypoints, [[100.5, 110], [130, 121], [200, 120]])
    np.testing.assert_array_equal(records[1].keypoints, [[90, 100], [120, 101], [190, 102]])
    np.testing.assert_array_equal(records[2].keypoints, [[10, 31], [20, 30], [60, 32]])
    assert records[0].keypoints.dtype == np.float32 and (records[0].width, records[0].height) == (256, 256)


def test_plugin_yields_rgb_images_and_meta(folder: Path) -> None:
    dataset = build_plugin("dataset", {"name": "labelme", "root": str(folder), "split": "test"})
    samples = list(dataset)
    assert len(dataset) == len(samples) == 3
    expected = cv2.imread(str(folder / "images/test256/a.png"))[..., ::-1]
    np.testing.assert_array_equal(samples[0].image, expected)
    assert samples[0].meta.mm_per_px == pytest.approx(0.78)
    assert samples[0].meta.sequence is None
    assert samples[0].keypoints.shape == (3, 2)


def test_write_then_read_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (256, 256, 3), dtype=np.uint8)
    points = np.array([[101.25, 140.5], [130.75, 141.0], [190.0, 139.5]], dtype=np.float32)
    write_sample(tmp_path, "train", "s0", image, points, {"mm_per_px": 0.65, "roi_box": [10, 20, 256, 256]})
    dataset = build_plugin("dataset", {"name": "labelme", "root": str(tmp_path), "split": "train"})
    (sample,) = list(dataset)
    np.testing.assert_array_equal(sample.image, image)
    np.testing.assert_array_equal(sample.keypoints, points)
    assert sample.meta.mm_per_px == pytest.approx(0.65)
    assert sample.meta.roi_box == (10, 20, 256, 256)
    doc = json.loads((tmp_path / "labels/train256/s0.json").read_text())
    assert [s["label"] for s in doc["shapes"]] == ["P_w", "P_r1", "P_r2"]
    assert (tmp_path / "labels/train256" / doc["imagePath"]).resolve().is_file()


def test_fingerprint_follows_content(folder: Path) -> None:
    config = {"name": "labelme", "root": str(folder), "split": "test"}
    first = build_plugin("dataset", config).fingerprint()
    assert first == build_plugin("dataset", config).fingerprint()
    _json(folder / "labels/test256/b.json", [_shape("1", 91, 100), _shape("2", 120, 101), _shape("3", 190, 102)])
    assert build_plugin("dataset", config).fingerprint() != first


def test_every_bad_file_is_reported_at_once(folder: Path) -> None:
    images, labels = split_dirs(folder, "test")
    _png(images / "two_points.png", 4)
    _json(labels / "two_points.json", [_shape("P_w", 1, 2), _shape("P_r1", 3, 4)])
    (images / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n not really a png")
    _json(labels / "broken.json", [_shape("P_w", 1, 2), _shape("P_r1", 3, 4), _shape("P_r2", 5, 6)])
    _json(labels / "orphan.json", [_shape("P_w", 1, 2), _shape("P_r1", 3, 4), _shape("P_r2", 5, 6)])
    _png(images / "unlabelled.png", 5)
    _png(images / "garbled.png", 6)
    (labels / "garbled.json").write_text("{not json")
    _png(images / "outside.png", 7)
    _json(labels / "outside.json", [_shape("P_w", 1, 2), _shape("P_r1", 300, 4), _shape("P_r2", 5, 6)])
    _png(images / "twice.png", 8)
    _json(labels / "twice.json", [_shape("P_w", 1, 2), _shape("P_w", 3, 4), _shape("P_r2", 5, 6)])

    with pytest.raises(BadInputError) as caught:
        scan_split(folder, "test")
    reasons = {p.path.name: p.reason for p in caught.value.problems}
    assert set(reasons) == {
        "two_points.json", "broken.png", "orphan.json", "unlabelled.png", "garbled.json", "outside.json", "twice.json",
    }
    assert "found 2" in reasons["two_points.json"]
    assert "does not decode" in reasons["broken.png"]
    assert "label without its image" in reasons["orphan.json"]
    assert "image without its label" in reasons["unlabelled.png"]
    assert "JSON" in reasons["garbled.json"]
    assert "outside" in reasons["outside.json"]
    assert "once" in reasons["twice.json"]
    message = str(caught.value)
    assert all(name in message for name in reasons)


@pytest.mark.parametrize("root", ["", "does/not/exist"])
def test_missing_root_names_path_and_layout(root: str, tmp_path: Path) -> None:
    with pytest.raises(BadInputError) as caught:
        build_plugin("dataset", {"name": "labelme", "root": root and str(tmp_path / root)})
    message = str(caught.value)
    assert "images/test256" in message and "labels/test256" in message
    assert (root or "dataset.root is empty") in message


def test_empty_root_reports_missing_folders(tmp_path: Path) -> None:
    with pytest.raises(BadInputError) as caught:
        build_plugin("dataset", {"name": "labelme", "root": str(tmp_path), "split": "val"})
    assert {p.path for p in caught.value.problems} == set(split_dirs(tmp_path, "val"))


def test_read_image_refuses_garbage(tmp_path: Path) -> None:
    (tmp_path / "x.png").write_bytes(b"garbage")
    with pytest.raises(ImageError, match="does not decode"):
        read_image(tmp_path / "x.png")


@pytest.mark.parametrize("height, width", [(1, 1), (1, 7), (5, 1), (3, 256), (256, 256), (1080, 1920)])
def test_png_encoding_decodes_to_the_same_pixels(tmp_path: Path, height: int, width: int) -> None:
    # smooth rows and noise, so the Sub filter wraps around 0 and 255
    rng = np.random.default_rng(height * width)
    ramp = np.linspace(0, 255, width, dtype=np.float64)[None, :, None] + 60 * np.arange(3)
    image = ((ramp + rng.normal(0, 40, (height, width, 3))) % 256).astype(np.uint8)
    path = tmp_path / "x.png"
    path.write_bytes(encode_png(image))
    np.testing.assert_array_equal(read_image(path), image)
    with Image.open(path) as decoded:
        assert decoded.mode == "RGB"
        np.testing.assert_array_equal(np.asarray(decoded), image)


@pytest.mark.parametrize("image", [np.zeros((4, 4), np.uint8), np.zeros((4, 4, 4), np.uint8), np.zeros((4, 4, 3), np.uint16)])
def test_png_encoding_refuses_what_is_not_8_bit_rgb(image: np.ndarray) -> None:
    with pytest.raises(ValueError, match="H×W×3 uint8"):
        encode_png(image)
