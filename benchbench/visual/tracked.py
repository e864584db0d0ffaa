"""A video of the RoI with the tracked points drawn, coloured by verdict (the paper's Fig. 12)."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

import cv2
import numpy as np

from benchbench.core.keypoints import displacement_mm
from benchbench.data.video import VideoWriter
from benchbench.visual.points import draw_points, scaled_points
from benchbench.visual.video import write_video

VERDICT_COLOURS: dict[str, tuple[int, int, int]] = {
    "accepted": (40, 220, 40),
    "corrected": (255, 170, 0),
    "inherited": (240, 40, 40),
}
"""RGB colour of the points for each verdict."""


def draw_tracked_frame(
    image: np.ndarray,
    points: np.ndarray,
    verdict: str,
    mm_per_px: float | None = None,
    scale: int = 2,
    caption: str = "",
) -> np.ndarray:
    """The RGB image enlarged `scale` times with P_w, P_r1 (filled), P_r2 (ring), the D line and a caption."""
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"expected an H×W×3 uint8 RGB image, got {image.shape} {image.dtype}")
    canvas = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST) if scale != 1 else image.copy()
    colour = VERDICT_COLOURS.get(verdict, (255, 255, 255))
    pts = np.asarray(points, dtype=np.float64)
    if np.all(np.isfinite(pts)):
        at = np.round(scaled_points(pts, scale)).astype(int)
        cv2.line(canvas, (int(at[1][0]), int(at[1][1])), (int(at[0][0]), int(at[1][1])), colour, 1, cv2.LINE_AA)
        draw_points(canvas, pts, scale, [colour] * 3, radii=(3 * scale, 3 * scale, 2 * scale), thickness=(-1, -1, 1))
    text = caption
    if mm_per_px is not None and np.all(np.isfinite(pts[:2, 0])):
        text = f"{caption}  D = {float(displacement_mm(pts, mm_per_px)):.1f} mm".strip()
    text = f"{text}  {verdict}".strip()
    (width, height), baseline = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)
    cv2.rectangle(canvas, (2, 2), (10 + width, 10 + height + baseline), (0, 0, 0), -1)
    cv2.putText(canvas, text, (6, 6 + height), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv2.LINE_AA)
    return canvas


def write_tracked_video(
    images: Iterable[np.ndarray],
    points: np.ndarray,
    verdicts: Sequence[str],
    path: str | Path,
    fps: float,
    mm_per_px: float | None = None,
    scale: int = 2,
) -> Path:
    """Write an .mp4 (mp4v) or .avi (MJPG) of RGB uint8 RoI images with their (N, 3, 2) tracked points drawn."""
    path = Path(path)
    if path.suffix.lower() not in VideoWriter.FOURCC:
        raise ValueError(f"video file must end in {' or '.join(VideoWriter.FOURCC)}, got {path.name!r}")
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 3 or points.shape[1:] != (3, 2) or len(points) != len(verdicts):
        raise ValueError(f"points must be (N, 3, 2) with one verdict per frame, got {points.shape} and {len(verdicts)}")

    def drawn() -> Iterable[np.ndarray]:
        for k, image in enumerate(images):
            if k >= len(points):
                raise ValueError(f"more images than the {len(points)} frames of points")
            yield draw_tracked_frame(image, points[k], verdicts[k], mm_per_px, scale, caption=f"frame {k}")

    count = write_video(path, drawn(), fps)
    if count != len(points):
        raise ValueError(f"{count} images for {len(points)} frames of points")
    return path
