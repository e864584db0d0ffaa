"""Sub-pixel lateral registration of an image band between two frames: how far the wheel's or the rail's outline moved in x.

A band is a few rows of the RoI around a point (the flange outline about P_w, the rail head
about P_r1 and P_r2). The reference band's inner part is matched by normalised cross-correlation
along x against the current frame's band, the peak refined by a parabola through its neighbours.
Only x is searched: the rail head looks the same all along its length (its edges say nothing of
a shift along them), and the background that runs past moves in y.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np


@dataclass(frozen=True)
class Band:
    """Rows [top, bottom) and columns [left, right) of an image, in pixels."""

    top: int
    bottom: int
    left: int
    right: int

    @classmethod
    def clipped(cls, left: float, right: float, top: float, bottom: float, shape: tuple[int, ...]) -> "Band":
        """The band of columns [left, right) and rows [top, bottom), rounded and clipped to an image of `shape`."""
        height, width = shape[:2]
        return cls(int(np.clip(round(top), 0, height)), int(np.clip(round(bottom), 0, height)),
                   int(np.clip(round(left), 0, width)), int(np.clip(round(right), 0, width)))


@dataclass(frozen=True)
class Shift:
    """The x-shift in px of a band from the reference frame to the current one, and the correlation at it (−1 … 1)."""

    dx: float
    score: float


NO_SHIFT = Shift(dx=float("nan"), score=-1.0)
ROW_SLACK = 1
"""Rows a FrameKey is searched above and below its own, for the bounce of the wheel and the rail."""
ROW_PREFERENCE = 0.05
"""How much better another row must match than the key's own to be taken."""
STRONG_GRADIENT_QUANTILE = 0.9
"""Quantile of a key's gradient magnitudes taken as the level of its strong gradients, against which its pixels'
changes between views are weighed."""


def prepared(image: np.ndarray, blur_sigma: float) -> np.ndarray:
    """H×W float32 x-gradient of an H×W×3 uint8 RGB image's grey, smoothed first so that the correlation peak is round.

    The x-gradient keeps the outlines that move laterally (the flange's silhouette, the rail head's
    edges) and drops the sleepers' horizontal bands that run past behind them.
    """
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32)
    if blur_sigma > 0:
        grey = cv2.GaussianBlur(grey, (0, 0), blur_sigma)
    return cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)


def subpixel_peak(scores: np.ndarray) -> tuple[float, float]:
    """(position, value) of the maximum of a (K,) score curve, refined by the parabola through it and its neighbours."""
    k = int(np.argmax(scores))
    if 0 < k < len(scores) - 1:
        left, centre, right = float(scores[k - 1]), float(scores[k]), float(scores[k + 1])
        curvature = left - 2.0 * centre + right
        if curvature < 0:
            offset = 0.5 * (left - right) / curvature
            return k + offset, centre - 0.25 * (left - right) * offset
    return float(k), float(scores[k])


def key_patch(image: np.ndarray, band: Band, search: int) -> np.ndarray | None:
    """The inner part of `band` (less `search` columns on each side) in a prepared image, as a key's template; None
    where the band does not fit the image, is too small to match or has no texture."""
    inner = image[band.top : band.bottom, band.left + search : band.right - search]
    if band.left < 0 or band.right > image.shape[1] or inner.shape[0] < 2 or inner.shape[1] < 4 or float(inner.std()) < 1e-3:
        return None
    return inner.astype(np.float32)


def window(image: np.ndarray, rows: slice, left: int, right: int) -> np.ndarray | None:
    """The rows and columns [left, right) of an image to search a key in; None where they leave it."""
    if rows.start < 0 or rows.stop > image.shape[0] or left < 0 or right > image.shape[1]:
        return None
    return image[rows, left:right]


def band_shift(reference: np.ndarray, current: np.ndarray, band: Band, search: int) -> Shift:
    """The x-shift of `band` of the prepared `reference` image in the prepared `current` one, searched over ±`search` px.

    NO_SHIFT where the band is too small to match (it left the image) or has no texture.
    """
    template = key_patch(reference, band, search)
    searched = window(current, slice(band.top, band.bottom), band.left, band.right)
    if template is None or searched is None:
        return NO_SHIFT
    scores = cv2.matchTemplate(searched, template, cv2.TM_CCOEFF_NORMED)[0]
    position, score = subpixel_peak(scores)
    return Shift(dx=position - search, score=score)


@dataclass
class StructureKey:
    """A band's key made of several frames: the per-pixel median of their prepared bands, in which what runs past
    behind the band drops out, matched on its strongest gradients only."""

    frames: int
    """Frames whose median is the key."""
    mask_share: float
    """Share of the key's pixels, those of the weakest gradient, left out of the match."""
    search: int
    """Largest x-shift searched from the key's place, px."""
    band: Band | None = None
    top: float = 0.0
    """The band's top row when the key was begun, unrounded."""
    patches: list[np.ndarray] = field(default_factory=list)
    template: np.ndarray | None = None
    mask: np.ndarray | None = None
    dx: float = 0.0
    """Displacement in x since the key, as last measured."""
    fails: int = 0
    """Frames in a row that did not match."""

    @property
    def ready(self) -> bool:
        """Whether the key is made (its frames collected)."""
        return self.template is not None

    def add(self, image: np.ndarray, band: Band, top: float) -> bool:
        """Collect one frame's band (the first fixes the band); False where the band does not fit the image."""
        if self.band is None:
            self.band, self.top = band, top
        inner = key_patch(image, self.band, self.search)
        if inner is None:
            return False
        self.patches.append(inner)
        if len(self.patches) >= self.frames:
            template = np.median(np.stack(self.patches), axis=0).astype(np.float32)
            strength = np.abs(template)
            self.mask = (strength >= np.quantile(strength, self.mask_share)).astype(np.float32)
            self.template, self.patches = template, []
        return True

    def match(self, image: np.ndarray, top: float) -> Shift:
        """The x-displacement since the key of its band in a prepared image whose band's top row is now `top`, searched
        ±`search` px about the last displacement and ±1 row; NO_SHIFT where the region leaves the image."""
        assert self.band is not None and self.template is not None and self.mask is not None
        b = self.band
        ox, oy = int(round(self.dx)), int(round(top - self.top))
        searched = window(image, slice(b.top + oy - 1, b.bottom + oy + 1), b.left + ox, b.right + ox)
        if searched is None:
            return NO_SHIFT
        scores = cv2.matchTemplate(searched, self.template, cv2.TM_CCORR_NORMED, mask=self.mask)
        row = int(np.argmax(scores.max(axis=1)))
        position, score = subpixel_peak(scores[row])
        return Shift(dx=ox + position - self.search, score=score)


@dataclass
class FrameKey:
    """A band of one prepared frame as a key, matched in x about its last displacement and ±ROW_SLACK rows about its
    own; its template can be remade once from several matched frames (add_view), without the pixels that changed."""

    template: np.ndarray
    band: Band
    search: int
    """Largest x-shift searched about the last displacement, px."""
    dx: float = 0.0
    """Displacement in x since the key, as last measured."""
    frames: int = 1
    """Matched frames from whose views the template is remade; 1: the key frame's band stays the template."""
    unsteady_share: float = 0.0
    """Share of the remade template's pixels, those that changed most between its views, left out of the match."""
    mask: np.ndarray | None = None
    """Pixels of the template matched (1) or left out (0); None: all of them."""
    views: list[np.ndarray] = field(default_factory=list)
    """Matched frames' bands, moved back by their displacements, from which the template is remade."""

    @classmethod
    def of(cls, image: np.ndarray, band: Band, search: int, frames: int = 1,
           unsteady_share: float = 0.0) -> "FrameKey | None":
        """The key of `band` in a prepared image, to be remade from `frames` views; None where the band does not fit
        the image or has no texture."""
        template = key_patch(image, band, search)
        return None if template is None else cls(template, band, search, frames=frames, unsteady_share=unsteady_share)

    def match(self, image: np.ndarray, about: float | None = None) -> Shift:
        """The x-displacement since the key in a prepared image, searched about `about` (default: the last one);
        NO_SHIFT where the band leaves the image."""
        b, ox = self.band, int(round(self.dx if about is None else about))
        searched = window(image, slice(b.top - ROW_SLACK, b.bottom + ROW_SLACK), b.left + ox, b.right + ox)
        if searched is None:
            return NO_SHIFT
        scores = cv2.matchTemplate(searched, self.template, cv2.TM_CCOEFF_NORMED, mask=self.mask)
        best = scores.max(axis=1)
        # another row only where it matches clearly better: along a slanted outline a row's shift stands in for an
        # x-shift, and the x-shift would be under-measured
        row = int(np.argmax(best)) if best.max() > best[ROW_SLACK] + ROW_PREFERENCE else ROW_SLACK
        position, score = subpixel_peak(scores[row])
        return Shift(dx=ox + position - self.search, score=score)

    @property
    def learning(self) -> bool:
        """Whether the template is still to be remade from views of matched frames (it is remade once)."""
        return self.mask is None and self.frames > 1

    def add_view(self, image: np.ndarray, dx: float) -> None:
        """Add a matched prepared frame's band, moved back by `dx`, to the key; once `frames` are added, the template is
        their per-pixel median, matched without its `unsteady_share` of pixels that changed most between them."""
        b, width = self.band, self.template.shape[1]
        columns = np.arange(width, dtype=np.float32) + (b.left + self.search + dx)
        if columns[0] < 1 or columns[-1] > image.shape[1] - 3:
            return
        rows = np.arange(b.top, b.bottom, dtype=np.float32)
        map_x, map_y = np.meshgrid(columns, rows)
        # cubic interpolation: the band at the key's place to a fraction of a pixel, its outlines as sharp as in a frame
        self.views.append(cv2.remap(image, map_x, map_y, cv2.INTER_CUBIC))
        if len(self.views) < self.frames:
            return
        views = np.stack(self.views)
        template = np.median(views, axis=0).astype(np.float32)
        strength = np.abs(template)
        # a pixel's change against its own gradient plus the band's strong ones: what runs past behind the band changes
        # by as much as an outline is strong, while an outline's own contrast changes by a share of it (with what
        # is behind it), so it is kept
        level = float(np.quantile(strength, STRONG_GRADIENT_QUANTILE))
        unsteady = np.median(np.abs(views - template), axis=0) / (strength + level + 1e-6)
        self.template, self.views = template, []
        self.mask = (unsteady <= np.quantile(unsteady, 1.0 - self.unsteady_share)).astype(np.float32)
