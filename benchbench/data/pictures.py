"""Pictures of datasets: points drawn on samples, contact sheets, short clips of sequences."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import cv2
import numpy as np

from benchbench.core.contracts import Sample
from benchbench.visual.points import draw_points
from benchbench.visual.video import write_video


def marked_copy(image: np.ndarray, keypoints: np.ndarray | None, scale: float = 1.0, radius: int = 4) -> np.ndarray:
    """A copy of an RGB image resized by `scale` with P_w, P_r1, P_r2 drawn as rings (subpixel centres)."""
    out = image if scale == 1.0 else cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    return draw_points(np.ascontiguousarray(out).copy(), keypoints, scale, radii=(radius,) * 3)


def draw_box(image: np.ndarray, box: tuple[int, int, int, int] | None, scale: float, colour=(255, 220, 0)) -> np.ndarray:
    """Draw an (x, y, w, h) box, given in unscaled pixels, on an image scaled by `scale` (in place)."""
    if box is not None:
        x, y, w, h = (int(round(v * scale)) for v in box)
        cv2.rectangle(image, (x, y), (x + w - 1, y + h - 1), colour, 1, cv2.LINE_AA)
    return image


def grid(tiles: list[np.ndarray], columns: int, gap: int = 2) -> np.ndarray:
    """Tiles of one size in rows of `columns`, separated by a dark gap."""
    h, w = tiles[0].shape[:2]
    rows = -(-len(tiles) // columns)
    sheet = np.full((rows * (h + gap) - gap, columns * (w + gap) - gap, 3), 16, dtype=np.uint8)
    for k, tile in enumerate(tiles):
        r, c = divmod(k, columns)
        sheet[r * (h + gap): r * (h + gap) + h, c * (w + gap): c * (w + gap) + w] = tile
    return sheet


def contact_sheet(crops: Iterable[Sample], frames: Iterable[Sample], columns: int = 8, frame_scale: float = 0.25,
                  crop_scale: float = 1.0) -> np.ndarray:
    """Crops (scaled) with their points in a grid, above full frames (scaled) with points and RoI box."""
    crop_tiles = [marked_copy(s.image, s.keypoints, crop_scale, 4 if crop_scale >= 1 else 3) for s in crops]
    frame_tiles = [draw_box(marked_copy(s.image, s.keypoints, frame_scale, 3), s.meta.roi_box, frame_scale) for s in frames]
    parts = []
    if crop_tiles:
        parts.append(grid(crop_tiles, columns))
    if frame_tiles:
        width = parts[0].shape[1] if parts else None
        per_row = max(1, (width + 2) // (frame_tiles[0].shape[1] + 2)) if width else 4
        block = grid(frame_tiles, per_row)
        if width and block.shape[1] < width:
            block = np.pad(block, ((0, 0), (0, width - block.shape[1]), (0, 0)), constant_values=16)
        parts.append(block)
    gap = np.full((6, parts[0].shape[1], 3), 16, dtype=np.uint8)
    return np.concatenate([p for part in parts for p in (part, gap)][:-1], axis=0)


def write_sheet(path: Path, sheet: np.ndarray) -> Path:
    """Write a contact sheet as PNG, compressed hard (it is meant to be committed); folders created."""
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if not ok:
        raise OSError(f"could not encode {path}")
    path.write_bytes(encoded.tobytes())
    return path


def write_clip(path: Path, samples: Iterable[Sample], fps: float, scale: float = 2.0) -> int:
    """Write a clip of samples with their points and frame/corner-case caption; returns frames written."""
    return write_video(path, (captioned(marked_copy(sample.image, sample.keypoints, scale, 5), sample) for sample in samples),
                       fps)


def captioned(frame: np.ndarray, sample: Sample) -> np.ndarray:
    """The frame with its sequence, frame number, time and corner case written at the top left (in place)."""
    caption = f"{sample.meta.sequence} #{sample.meta.frame} {sample.meta.time_s:5.2f}s {sample.meta.corner_case or ''}"
    cv2.putText(frame, caption, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return frame
