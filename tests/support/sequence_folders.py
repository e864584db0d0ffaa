"""A small labelled sequence folder written by hand: PNG frames, gt.csv and meta.json."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from benchbench.data.labelme import write_image
from benchbench.data.sequence_layout import FRAMES_DIR, GT, META

SIZE = 256


def write_sequence(folder: Path, frames: int = 3, **meta: object) -> Path:
    """A labelled sequence of SIZE×SIZE PNG frames with its gt.csv and meta.json (`meta` added to it)."""
    rng = np.random.default_rng(0)
    for k in range(frames):
        (folder / FRAMES_DIR).mkdir(parents=True, exist_ok=True)
        write_image(folder / FRAMES_DIR / f"{k:06d}.png", rng.integers(0, 256, (SIZE, SIZE, 3), dtype=np.uint8))
    rows = [f"{k},{k / 25!r},70,160,120,160,180,160" for k in range(frames)]
    (folder / GT).write_text("frame,time_s,x_w,y_w,x_r1,y_r1,x_r2,y_r2\n" + "\n".join(rows) + "\n")
    (folder / META).write_text(json.dumps({"fps": 25.0, "mm_per_px": 0.5, **meta}))
    return folder
