"""A picture of every corruption at a few severities on one crop (the paper's Fig. 6)."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import cv2
import numpy as np

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Corruption
from benchbench.visual.points import draw_points


def corrupted_tiles(
    image: np.ndarray,
    keypoints: np.ndarray | None,
    corruption: Corruption,
    severities: Sequence[int],
    seed: int,
) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """The image through one corruption at each severity, all from the same seed, so a row shows
    the same random draw growing stronger."""
    return [corruption(image, s, np.random.default_rng(seed), keypoints) for s in severities]


def tile(image: np.ndarray, keypoints: np.ndarray | None, cell: int, label: str) -> np.ndarray:
    """The image scaled to cell×cell with its keypoints marked (if given) and a label."""
    out = cv2.resize(image, (cell, cell), interpolation=cv2.INTER_AREA)
    size = max(7, cell // 14)
    draw_points(out, keypoints, cell / max(image.shape[:2]), radii=(size,) * 3, thickness=(2,) * 3, cross=True)
    caption(out, label)
    return out


def caption(image: np.ndarray, text: str) -> None:
    """Write text in the top-left corner of an image, white on a dark band (in place)."""
    scale = max(0.35, image.shape[1] / 400)
    (width, height), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    cv2.rectangle(image, (0, 0), (width + 6, height + base + 4), (0, 0, 0), -1)
    cv2.putText(image, text, (3, height + 2), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)


def render_grid(
    image: np.ndarray,
    keypoints: np.ndarray | None,
    names: Sequence[str],
    severities: Sequence[int] = (1, 3, 5),
    seed: int = 0,
    cell: int = 160,
    groups: int = 2,
    params: Mapping[str, Mapping[str, Any]] | None = None,
) -> np.ndarray:
    """An RGB grid: the clean image on top, then per corruption one row of its severities, the
    rows split into `groups` side-by-side columns. Keypoint markers show on geometric rows.
    `params` holds config overrides per corruption name."""
    gap = max(2, cell // 40)
    rows = []
    for index, name in enumerate(names):
        corruption = build_plugin("corruption", {**(params or {}).get(name, {}), "name": name})
        tiles = corrupted_tiles(image, keypoints, corruption, severities, seed * 1000 + index)
        cells = [
            tile(out, moved if corruption.geometric else None, cell, f"{name} {s}")
            for (out, moved), s in zip(tiles, severities)
        ]
        rows.append(join(cells, axis=1, gap=gap))
    per_group = -(-len(rows) // groups)
    blank = np.full_like(rows[0], 255)
    columns = [join(rows[g * per_group : (g + 1) * per_group] + [blank] * (per_group * (g + 1) - len(rows)), 0, gap)
               for g in range(groups)]
    body = join(columns, axis=1, gap=4 * gap)
    clean = tile(image, keypoints, cell, "clean")
    header = np.full((cell, body.shape[1], 3), 255, np.uint8)
    header[:, :cell] = clean
    return join([header, body], axis=0, gap=4 * gap)


def join(images: Sequence[np.ndarray], axis: int, gap: int) -> np.ndarray:
    """Images concatenated along an axis (0: down, 1: across) with white gaps between them."""
    spacer_shape = list(images[0].shape)
    spacer_shape[axis] = gap
    spacer = np.full(spacer_shape, 255, np.uint8)
    parts: list[np.ndarray] = []
    for i, image in enumerate(images):
        parts.extend([spacer, image] if i else [image])
    return np.concatenate(parts, axis=axis)
