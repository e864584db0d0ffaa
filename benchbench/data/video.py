"""Reading video files frame by frame as RGB, with clear errors for files that do not open."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np


@dataclass
class VideoInfo:
    """What a video file says about itself."""

    path: Path
    frames: int
    fps: float
    width: int
    height: int


class VideoError(ValueError):
    """A video that cannot be used; the message says why."""


def probe_video(path: str | Path) -> VideoInfo:
    """Open a video, read its first frame and its header; raises VideoError saying what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise VideoError("no such file")
    capture = cv2.VideoCapture(str(path))
    try:
        if not capture.isOpened():
            raise VideoError("does not open as a video (unknown container or codec)")
        ok, frame = capture.read()
        if not ok or frame is None:
            raise VideoError("opens but yields no frame")
        return VideoInfo(
            path=path,
            frames=int(capture.get(cv2.CAP_PROP_FRAME_COUNT)),
            fps=float(capture.get(cv2.CAP_PROP_FPS) or 0.0),
            width=frame.shape[1],
            height=frame.shape[0],
        )
    finally:
        capture.release()


def iter_video(path: str | Path, limit: int = 0) -> Iterator[np.ndarray]:
    """The frames of a video as H×W×3 uint8 RGB, in order (at most `limit` if > 0)."""
    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise VideoError(f"{path}: does not open as a video")
    count = 0
    try:
        while not limit or count < limit:
            ok, frame = capture.read()
            if not ok:
                break
            count += 1
            yield cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
    finally:
        capture.release()


class VideoWriter:
    """Writes RGB frames to an mp4 (mp4v) or avi (MJPG) file."""

    FOURCC = {".mp4": "mp4v", ".avi": "MJPG"}

    def __init__(self, path: str | Path, fps: float, size: tuple[int, int]) -> None:
        self.path = Path(path)
        fourcc = self.FOURCC.get(self.path.suffix.lower())
        if fourcc is None:
            raise ValueError(f"{self.path}: video suffix must be one of {', '.join(self.FOURCC)}")
        self.writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*fourcc), fps, size)
        if not self.writer.isOpened():
            raise OSError(f"{self.path}: OpenCV cannot write {fourcc} video here")

    def write(self, frame: np.ndarray) -> None:
        """Append one RGB frame."""
        self.writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))

    def close(self) -> None:
        """Finish the file."""
        self.writer.release()
