"""Following points from frame to frame in a sequence: where template_line looks for them on the next frame.

A point is looked for near its place on the last frame, moved by the detector's bias, and never
further than max_drift_px from its place on the sequence's first frame, so a track cannot run away.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class FrameTrack:
    """The places of P_w, P_r1, P_r2 on the last frame and on the first frame of a sequence."""

    previous: np.ndarray
    """(3, 2): each point's last place found (a point lost on a frame keeps its place before)."""
    origin: np.ndarray
    """(3, 2): the points' places on the first frame, which bound every search."""
    max_drift_px: int

    def near(self, place: np.ndarray, k: int) -> np.ndarray:
        """A place of point k kept within max_drift_px of its first-frame place."""
        drift = self.max_drift_px
        return self.origin[k] + np.clip(place - self.origin[k], -drift, drift)

    def expected(self, k: int, bias: np.ndarray) -> np.ndarray | None:
        """Where point k is looked for next (its last place plus the detector's bias, bounded); None where it was never found."""
        if not np.isfinite(self.previous[k]).all():
            return None
        return self.near(self.previous[k] + bias[k], k)

    def follow(self, points: np.ndarray) -> None:
        """Take one frame's (3, 2) points as the last places; a NaN point keeps its last place."""
        self.previous = np.where(np.isfinite(points), points, self.previous)
