"""Frames written as a video file, the writer opened at the first frame's size."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from benchbench.data.video import VideoWriter


def write_video(path: str | Path, frames: Iterable[np.ndarray], fps: float) -> int:
    """Write H×W×3 uint8 RGB frames of one size as an .mp4 (mp4v) or .avi (MJPG); returns the frames written."""
    path = Path(path)
    writer: VideoWriter | None = None
    count = 0
    try:
        for frame in frames:
            size = (frame.shape[1], frame.shape[0])
            if writer is None:
                path.parent.mkdir(parents=True, exist_ok=True)
                writer = VideoWriter(path, float(fps), size)
                first = size
            if size != first:
                raise ValueError(f"frame {count} is {size[0]}×{size[1]}, the first was {first[0]}×{first[1]}")
            writer.write(frame)
            count += 1
    finally:
        if writer is not None:
            writer.close()
    return count
