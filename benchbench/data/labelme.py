"""The paper's LabelMe layout: DIR/images/<split>256/*.png beside DIR/labels/<split>256/*.json.

Each JSON holds one point shape per virtual point (`shapes[k].points[0]`). Points are
assigned to P_w, P_r1, P_r2 by shape label where every label names one of them (``P_w``,
``Pw``, ``p-r1`` ... all count), else, where no label names one, by the order of the shapes;
labels naming only some of them are refused. benchbench writes its own
extras (mm_per_px, RoI box, scene parameters) under the top-level key ``benchbench``, which
LabelMe ignores.
"""

from __future__ import annotations

import io
import json
import re
import struct
import warnings
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from isal import isal_zlib
from PIL import Image

from benchbench.core.problems import Problem, raise_if_any
from benchbench.core.keypoints import POINT_NAMES
from benchbench.core.ranges import is_finite_number, is_number
from benchbench.data.values import box_problem, outside_problem, positive_problem

IMAGE_SUFFIXES: tuple[str, ...] = (".png", ".jpg", ".jpeg", ".bmp")
EXTRA_KEY = "benchbench"
LABELME_VERSION = "5.2.1"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@dataclass
class LabelMeRecord:
    """One labelled image of a LabelMe folder: where it is, its points and its extras."""

    image_path: Path
    label_path: Path
    keypoints: np.ndarray
    width: int
    height: int
    extra: dict[str, Any] = field(default_factory=dict)


class LabelError(ValueError):
    """One label file that cannot be used; the message says why."""


class ImageError(ValueError):
    """An image file that cannot be used; the message says why."""


def split_dirs(root: str | Path, split: str, suffix: str = "256") -> tuple[Path, Path]:
    """The images and labels folders of one split: (root/images/<split><suffix>, root/labels/<split><suffix>)."""
    root = Path(root)
    return root / "images" / f"{split}{suffix}", root / "labels" / f"{split}{suffix}"


def layout_help(root: str | Path, split: str, suffix: str = "256") -> str:
    """A sentence describing the expected layout of one split under root."""
    images, labels = split_dirs(root, split, suffix)
    return (
        f"expected PNG/JPEG images in {images}/ and one LabelMe JSON per image (same stem) in "
        f"{labels}/, each JSON with three point shapes (P_w, P_r1, P_r2)"
    )


def _point_index(label: object) -> int | None:
    """Index of a point name in POINT_NAMES for a shape label like 'P_w' or 'pr1', else None."""
    key = re.sub(r"[^a-z0-9]", "", str(label).lower())
    normalised = [re.sub(r"[^a-z0-9]", "", name.lower()) for name in POINT_NAMES]
    return normalised.index(key) if key in normalised else None


def parse_label(data: dict[str, Any]) -> np.ndarray:
    """(3, 2) float32 keypoints from a loaded LabelMe JSON; raises LabelError saying what is wrong."""
    shapes = data.get("shapes") if isinstance(data, dict) else None
    if not isinstance(shapes, list):
        raise LabelError("no 'shapes' list")
    points: list[tuple[float, float]] = []
    for k, shape in enumerate(shapes):
        pts = shape.get("points") if isinstance(shape, dict) else None
        if not isinstance(pts, list) or not pts:
            raise LabelError(f"shape {k} has no points")
        pair = pts[0]
        if not (isinstance(pair, list) and len(pair) == 2 and all(is_number(v) for v in pair)):
            raise LabelError(f"shape {k} point must be a pair of numbers [x, y], got {pair!r}")
        if not all(is_finite_number(v) for v in pair):
            raise LabelError(f"shape {k} point is not finite: {pair!r}")
        x, y = (float(v) for v in pair)
        points.append((x, y))
    if len(points) != 3:
        raise LabelError(f"expected 3 point shapes (P_w, P_r1, P_r2), found {len(points)}")
    indices = [_point_index(shape.get("label")) for shape in shapes]
    if any(i is not None for i in indices) and not all(i is not None for i in indices):
        # shape order would then put a named point in another's place (P_r1 first read as P_w)
        labels = [shape.get("label") for shape in shapes]
        raise LabelError(f"shape labels {labels} name some of {', '.join(POINT_NAMES)} but not all; "
                         "name each point once, or none (then the shapes' order is P_w, P_r1, P_r2)")
    if all(i is not None for i in indices):
        if sorted(indices) != [0, 1, 2]:
            labels = [shape.get("label") for shape in shapes]
            raise LabelError(f"shape labels {labels} do not name each of {', '.join(POINT_NAMES)} once")
        ordered = [points[indices.index(i)] for i in range(3)]
    else:
        ordered = points
    return np.asarray(ordered, dtype=np.float32)


def parse_extra(data: dict[str, Any]) -> dict[str, Any]:
    """benchbench's extras of a loaded LabelMe JSON, their mm_per_px and roi_box checked; raises LabelError."""
    extra = data.get(EXTRA_KEY)
    if extra is None:
        return {}
    if not isinstance(extra, dict):
        raise LabelError(f"'{EXTRA_KEY}' must be a JSON object, got {type(extra).__name__}")
    wrong = [problem for problem in (
        positive_problem(extra["mm_per_px"], "mm_per_px") if "mm_per_px" in extra else None,
        box_problem(extra["roi_box"]) if extra.get("roi_box") is not None else None,
    ) if problem]
    if wrong:
        raise LabelError("; ".join(wrong))
    return dict(extra)


def label_document(
    keypoints: np.ndarray, image_name: str, width: int, height: int, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """A LabelMe JSON document with one labelled point shape per virtual point."""
    shapes = [
        {
            "label": name,
            "points": [[float(x), float(y)]],
            "group_id": None,
            "description": "",
            "shape_type": "point",
            "flags": {},
        }
        for name, (x, y) in zip(POINT_NAMES, np.asarray(keypoints, dtype=np.float64))
    ]
    doc: dict[str, Any] = {
        "version": LABELME_VERSION,
        "flags": {},
        "shapes": shapes,
        "imagePath": image_name,
        "imageData": None,
        "imageHeight": int(height),
        "imageWidth": int(width),
    }
    if extra:
        doc[EXTRA_KEY] = extra
    return doc


MAX_PIXELS = 50_000_000
"""The most pixels (width × height) an image may declare: far more than a camera frame, and refused before
decoding, as a PNG of a few MB can declare 32000×32000 pixels (3 GB decoded)."""


def size_problem(data: np.ndarray) -> str | None:
    """What is wrong with the size an image file's header declares (more than MAX_PIXELS), else None."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as image:  # reads the header only
                width, height = image.size
    except Image.DecompressionBombError:  # Pillow's own limit, above MAX_PIXELS
        return f"declares more than {MAX_PIXELS} pixels; benchbench decodes images of at most {MAX_PIXELS}"
    except Exception:  # a format Pillow does not know: OpenCV's decoding decides
        return None
    if width * height > MAX_PIXELS:
        return f"declares {width}×{height} pixels; benchbench decodes images of at most {MAX_PIXELS}"
    return None


def read_image(path: str | Path) -> np.ndarray:
    """An 8-bit image file as H×W×3 uint8 RGB; ImageError where it does not decode, is too large or has more bits."""
    data = np.fromfile(str(path), dtype=np.uint8)
    too_large = size_problem(data) if data.size else None
    if too_large:
        raise ImageError(too_large)
    # ANYDEPTH keeps 16 bits as 16 bits: plain IMREAD_COLOR would drop the low byte, cutting 12-bit data to 4 bits
    image = cv2.imdecode(data, cv2.IMREAD_COLOR | cv2.IMREAD_ANYDEPTH) if data.size else None
    if image is None:
        raise ImageError("does not decode as an image")
    if image.dtype != np.uint8:
        raise ImageError(f"{image.dtype} samples; benchbench reads 8-bit images (convert it to 8 bits, "
                         f"scaling its own range to 0..255)")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    """One PNG chunk: length, type, data and the CRC of type and data."""
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", isal_zlib.crc32(data, isal_zlib.crc32(kind)))


def encode_png(image: np.ndarray) -> bytes:
    """An H×W×3 uint8 RGB image as an 8-bit RGB PNG, each row Sub-filtered and deflated at ISA-L's level 1."""
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"expected an H×W×3 uint8 image, got {image.dtype} {image.shape}")
    height, width = image.shape[:2]
    flat = image.reshape(height, 3 * width)
    # filter type 1 (Sub): each byte minus the same channel's byte of the pixel to its left, mod 256
    rows = np.empty((height, 1 + 3 * width), dtype=np.uint8)
    rows[:, 0] = 1
    rows[:, 1:4] = flat[:, :3]
    np.subtract(flat[:, 3:], flat[:, :-3], out=rows[:, 4:])
    # ISA-L deflates about three times as fast as zlib's fastest level (OpenCV's PNG default), into
    # smaller files: on generation's critical path, PNG encoding was as slow as rendering a full frame
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"".join([PNG_SIGNATURE, _png_chunk(b"IHDR", header),
                     _png_chunk(b"IDAT", isal_zlib.compress(rows, 1)), _png_chunk(b"IEND", b"")])


def write_image(path: str | Path, image: np.ndarray) -> None:
    """Write an H×W×3 uint8 RGB image (format from the suffix)."""
    path = Path(path)
    if path.suffix.lower() == ".png":
        path.write_bytes(encode_png(image))
        return
    ok, encoded = cv2.imencode(path.suffix, cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    if not ok:
        raise OSError(f"could not encode image for {path}")
    path.write_bytes(encoded.tobytes())


def write_sample(
    root: str | Path,
    split: str,
    stem: str,
    image: np.ndarray,
    keypoints: np.ndarray,
    extra: dict[str, Any] | None = None,
    suffix: str = "256",
) -> tuple[Path, Path]:
    """Write one image (PNG) and its LabelMe JSON into the layout; returns both paths."""
    images_dir, labels_dir = split_dirs(root, split, suffix)
    images_dir.mkdir(parents=True, exist_ok=True)
    labels_dir.mkdir(parents=True, exist_ok=True)
    image_path = images_dir / f"{stem}.png"
    label_path = labels_dir / f"{stem}.json"
    write_image(image_path, image)
    # imagePath relative to the JSON, as LabelMe itself writes it
    rel = Path("..", "..", "images", images_dir.name, image_path.name).as_posix()
    doc = label_document(keypoints, rel, image.shape[1], image.shape[0], extra)
    label_path.write_text(json.dumps(doc, indent=1))
    return image_path, label_path


def _image_size(path: Path) -> tuple[int, int] | str:
    """(width, height) of a usable image, else why it is not."""
    try:
        image = read_image(path)
    except ImageError as exc:
        return str(exc)
    return image.shape[1], image.shape[0]


def scan_split(root: str | Path, split: str, suffix: str = "256", check_images: bool = True) -> list[LabelMeRecord]:
    """Every labelled image of one split, sorted by name; raises BadInputError listing every bad file."""
    images_dir, labels_dir = split_dirs(root, split, suffix)
    problems: list[Problem] = []
    for folder in (images_dir, labels_dir):
        if not folder.is_dir():
            problems.append(Problem(folder, f"folder missing; {layout_help(root, split, suffix)}"))
    raise_if_any(problems, f"LabelMe split {split!r} under {root}")

    found = [p for p in sorted(images_dir.iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES]
    images = {p.stem: p for p in found}
    for stem in sorted(stem for stem, count in Counter(p.stem for p in found).items() if count > 1):
        twins = [p.name for p in found if p.stem == stem]  # one label, two images: which one it labels is unknown
        problems.append(Problem(images_dir / twins[0], f"images {', '.join(twins)} share the stem {stem!r}; "
                                                           "keep one image per label"))
    labels = {p.stem: p for p in sorted(labels_dir.iterdir()) if p.suffix.lower() == ".json"}
    if not images and not labels:
        problems.append(Problem(images_dir, f"no images and no labels; {layout_help(root, split, suffix)}"))
    for stem in sorted(set(images) - set(labels)):
        problems.append(Problem(images[stem], f"image without its label {labels_dir / (stem + '.json')}"))

    parsed: dict[str, tuple[np.ndarray, dict[str, Any]]] = {}
    for stem, label_path in labels.items():
        if stem not in images:
            problems.append(Problem(label_path, f"label without its image (no {stem}.* in {images_dir})"))
            continue
        try:
            data = json.loads(label_path.read_text(encoding="utf-8"))
            parsed[stem] = (parse_label(data), parse_extra(data))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:  # RecursionError: nested too deep
            problems.append(Problem(label_path, f"not readable UTF-8 JSON ({exc})"))
        except LabelError as exc:
            problems.append(Problem(label_path, str(exc)))

    stems = sorted(parsed)
    if check_images:
        # decoding is what proves an image usable; threads overlap it (cv2 releases the GIL)
        with ThreadPoolExecutor(max_workers=4) as pool:
            sizes = dict(zip(stems, pool.map(lambda s: _image_size(images[s]), stems)))
    else:
        sizes = {s: None for s in stems}

    records: list[LabelMeRecord] = []
    for stem in stems:
        keypoints, extra = parsed[stem]
        size = sizes[stem]
        if isinstance(size, str):
            problems.append(Problem(images[stem], size))
            continue
        width, height = size if size else (0, 0)
        outside = outside_problem(keypoints, width, height) if size else None
        if outside:
            problems.append(Problem(labels[stem], outside))
            continue
        records.append(LabelMeRecord(images[stem], labels[stem], keypoints, width, height, extra))
    raise_if_any(problems, f"LabelMe split {split!r} under {root}")
    return records
