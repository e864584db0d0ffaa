"""Anti-aliased polygons on a supersampled canvas, with their edges where the geometry puts them.

Shapes are drawn at SUPERSAMPLE sub-pixels per pixel in cv2's fixed point and averaged down, so
an edge's 50% crossing lies on the geometry to within a few hundredths of a pixel
(tests/test_data_render_edges.py).
"""

from __future__ import annotations

import cv2
import numpy as np

Window = tuple[int, int, int, int]
"""A window (x, y, w, h) of the full frame, in pixels."""
SHIFT = 4
SCALE = float(1 << SHIFT)
SUPERSAMPLE = 2
"""Shapes are drawn at this many sub-pixels per pixel and averaged down (INTER_AREA)."""
AA_SPREAD = 0.7
"""How far (sub-pixels) cv2's anti-aliased fill reaches outside a polygon; shapes are drawn
shrunk by it, so that an edge's 50% crossing lies on the geometry to within a few hundredths
of a pixel (tests/test_data_render_edges.py)."""
MAX_MITER = 4.0
OFF_CANVAS = 16.0
"""Sub-pixels beyond the canvas edge past which a polygon draws nothing on it (fixed_polygons)."""


def _area(polygons: np.ndarray) -> np.ndarray:
    """Signed areas (M,) of polygons (M, N, 2) by the shoelace formula."""
    nxt = np.concatenate([polygons[:, 1:], polygons[:, :1]], axis=1)
    return 0.5 * np.sum(polygons[..., 0] * nxt[..., 1] - nxt[..., 0] * polygons[..., 1], axis=1)


def shrink_polygons(polygons: np.ndarray, distance: float) -> np.ndarray:
    """Simple polygons (M, N, 2) with every edge moved `distance` inwards; each returned as is if too thin.

    Each comes out as it would alone: the arithmetic is elementwise and the sums run along each
    polygon, so shrinking a batch does not change a bit of any result (tests/test_data_render_edges.py).
    """
    pts = np.asarray(polygons, dtype=np.float64)
    area = _area(pts)
    edges = np.concatenate([pts[:, 1:], pts[:, :1]], axis=1) - pts
    length = np.linalg.norm(edges, axis=2, keepdims=True)
    flat = (np.abs(area) < 1e-9) | (length[..., 0] < 1e-12).any(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):  # flat polygons divide by 0; they are kept as they are
        # the inward normal is the edge turned towards the interior, which depends on the winding
        normals = np.stack([-edges[..., 1], edges[..., 0]], axis=2) / length * np.sign(area)[:, None, None]
        before = np.concatenate([normals[:, -1:], normals[:, :-1]], axis=1)
        miter = (before + normals) / np.maximum(1.0 + np.sum(before * normals, axis=2), 1.0 / MAX_MITER)[..., None]
        out = pts + distance * miter
        shrunk = _area(out)
    out[flat] = pts[flat]
    # a shape thinner than twice the distance would turn inside out: shrink it less
    thin = ~flat & ~((shrunk * area > 0) & (np.abs(shrunk) < np.abs(area)))
    if thin.any():
        out[thin] = shrink_polygons(pts[thin], distance / 2) if distance > AA_SPREAD / 8 else pts[thin]
    return out


def to_subpixels(pixels: np.ndarray) -> np.ndarray:
    """Window pixel coordinates (N, 2) in supersampled canvas sub-pixels; pixel centres stay at integers."""
    return (np.clip(np.asarray(pixels, dtype=np.float64), -1e6, 1e6) + 0.5) * SUPERSAMPLE - 0.5


def supersampled(image: np.ndarray) -> np.ndarray:
    """An H×W image as the (H·S)×(W·S) canvas that shapes are drawn on, each pixel repeated."""
    size = (image.shape[1] * SUPERSAMPLE, image.shape[0] * SUPERSAMPLE)
    return cv2.resize(image, size, interpolation=cv2.INTER_NEAREST)


def downsampled(canvas: np.ndarray) -> np.ndarray:
    """A supersampled canvas averaged back to pixels: each pixel the mean of its sub-pixels."""
    size = (canvas.shape[1] // SUPERSAMPLE, canvas.shape[0] // SUPERSAMPLE)
    return cv2.resize(canvas, size, interpolation=cv2.INTER_AREA)


def fixed_polygons(polygons: np.ndarray, shape: tuple[int, ...]) -> list[np.ndarray | None]:
    """Polygons (M, N, 2) in canvas sub-pixels shrunk and in cv2 fixed point, as fill_exact draws them; None off the canvas.

    One off the canvas changes no pixel of it, even drawn in one call with others: it adds an even
    number of edge crossings beside the canvas to each row, so the fill inside stays the same.
    Shrinking moves a point at most AA_SPREAD · 2√2 and the anti-aliased edge reaches about one
    sub-pixel further, so OFF_CANVAS leaves ample room; a crop skips most of the scene this way.
    """
    pts = np.asarray(polygons, dtype=np.float64)
    lo, hi = pts.min(axis=1), pts.max(axis=1)
    size = np.array([shape[1] - 1, shape[0] - 1], dtype=np.float64)
    reach = ((hi >= -OFF_CANVAS) & (lo <= size + OFF_CANVAS)).all(axis=1)
    fixed: list[np.ndarray | None] = [None] * len(pts)
    if reach.any():
        shrunk = np.round(shrink_polygons(pts[reach], AA_SPREAD) * SCALE).astype(np.int32)
        for k, q in zip(np.flatnonzero(reach), shrunk):
            fixed[k] = q
    return fixed


def fill_fixed(canvas: np.ndarray, fixed: list[np.ndarray], colour: tuple) -> None:
    """Fill polygons already in cv2 fixed point (from fixed_polygons) anti-aliased with one colour."""
    cv2.fillPoly(canvas, fixed, colour, cv2.LINE_AA, SHIFT)


def fill_exact(canvas: np.ndarray, polygons: np.ndarray | list[np.ndarray], colour: tuple) -> None:
    """Fill polygons ((M, N, 2), or a list of (N, 2)) in canvas sub-pixels anti-aliased, edges where the geometry puts them."""
    groups = [polygons] if isinstance(polygons, np.ndarray) else [np.asarray(q, dtype=np.float64)[None] for q in polygons]
    fixed = [q for group in groups for q in fixed_polygons(group, canvas.shape) if q is not None]
    if fixed:
        fill_fixed(canvas, fixed, colour)
