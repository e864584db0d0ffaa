"""A detector that puts P_w, P_r1, P_r2 on the three strongest vertical edges of an image band."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchbench.core.contracts import Detector, PluginConfig


@dataclass
class StrongestEdgesConfig(PluginConfig):
    """Where to look and how far apart edges must be."""

    row_from: int = 0
    row_to: int = 256
    min_separation: int = 8
    """Columns closer than this to a stronger edge are not edges of their own."""
    y: float = 160.0
    """The y given to every point (this detector only finds x)."""


class StrongestEdges(Detector):
    """Three strongest vertical edges of the band, left to right: P_w, P_r1, P_r2."""

    Config = StrongestEdgesConfig

    def predict(self, images: np.ndarray) -> np.ndarray:
        """N×3×2 points from N×H×W×3 uint8 images."""
        return np.stack([self._one(image) for image in images]).astype(np.float32)

    def _one(self, image: np.ndarray) -> np.ndarray:
        """Points of one image."""
        band = image[self.config.row_from : self.config.row_to].astype(np.float32).mean(axis=(0, 2))
        # An edge between columns j and j+1 sits at x = j + 0.5 (pixel centres at integers).
        strength = np.abs(np.diff(band))
        chosen: list[int] = []
        for column in np.argsort(strength)[::-1]:
            if all(abs(int(column) - c) >= self.config.min_separation for c in chosen):
                chosen.append(int(column))
            if len(chosen) == 3:
                break
        xs = sorted(c + 0.5 for c in chosen)
        xs += [float("nan")] * (3 - len(xs))
        return np.array([[x, self.config.y] for x in xs])
