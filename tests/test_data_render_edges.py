"""Rendered edges lie where the geometry puts them: the 50% crossing of a straight edge, to 0.1 px."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from benchbench.data.synthetic.raster import (
    AA_SPREAD, OFF_CANVAS, SCALE, SHIFT, downsampled, fill_exact, fixed_polygons, shrink_polygons, supersampled,
    to_subpixels,
)


def edge_position(profile: np.ndarray, low: float, high: float) -> float:
    """Where a rising step (pixel centres at integers) crosses 50%: the step of the same area.

    Pixel i covers [i − 0.5, i + 0.5); for a box-filtered step the unlit share of the row ends
    exactly at the edge, which linear interpolation between two pixels only approximates.
    """
    share = (np.asarray(profile, dtype=np.float64) - low) / (high - low)
    return -0.5 + float(np.sum(1.0 - share))


def render_band(left: float, right: float, angle_deg: float = 0.0, size: int = 64) -> np.ndarray:
    """A grey image with a white band between x = left and x = right (at row size/2), edges turned by angle."""
    image = np.full((size, size, 3), 40, dtype=np.uint8)
    canvas = supersampled(image)
    slope = np.tan(np.deg2rad(angle_deg))
    centre = size / 2
    top, bottom = -10.0, size + 10.0
    band = np.array([
        (left + slope * (top - centre), top), (right + slope * (top - centre), top),
        (right + slope * (bottom - centre), bottom), (left + slope * (bottom - centre), bottom),
    ])
    fill_exact(canvas, [to_subpixels(band)], (220, 220, 220))
    return downsampled(canvas)


@pytest.mark.parametrize("x", [20.0, 20.13, 20.25, 20.4, 20.5, 20.62, 20.75, 20.9])
def test_a_vertical_edge_renders_at_its_subpixel_position(x: float) -> None:
    image = render_band(x, 48.0)
    row = image[32, :34, 1]
    assert row[0] == 40 and row[-1] == 220
    assert edge_position(row, 40, 220) == pytest.approx(x, abs=0.1)
    # the band's far edge, falling from white to grey
    far = image[32, 34:, 1][::-1]
    assert edge_position(far, 40, 220) == pytest.approx(64 - 48.0 - 1, abs=0.1)


@pytest.mark.parametrize("angle", [8.0, 25.0])
@pytest.mark.parametrize("x", [20.2, 20.7])
def test_a_slanted_edge_renders_at_its_subpixel_position(angle: float, x: float) -> None:
    row = render_band(x, 48.0, angle)[32, :34, 1]
    assert edge_position(row, 40, 220) == pytest.approx(x, abs=0.1)


@pytest.mark.parametrize("width", [1.0, 1.5, 3.2])
def test_a_band_of_a_pixel_or_more_keeps_its_width(width: float) -> None:
    # narrower shapes come out about a pixel wide: cv2's anti-aliasing draws nothing thinner
    row = render_band(20.0, 20.0 + width)[32, :, 1].astype(np.float64)
    assert (row - 40).sum() / 180 == pytest.approx(width, abs=0.1)


def random_polygons(rng: np.random.Generator, centres: np.ndarray, vertices: int, spread: float) -> np.ndarray:
    """Polygons (len(centres), vertices, 2) around the centres: convex, concave and nearly flat ones."""
    count = len(centres)
    angles = np.sort(rng.uniform(0, 2 * np.pi, (count, vertices)), axis=1)
    radii = rng.uniform(0.2, spread, (count, vertices))
    polygons = np.stack([np.cos(angles) * radii, np.sin(angles) * radii], axis=-1)
    polygons[: count // 4, :, 1] *= 1e-3  # slivers, which would turn inside out
    polygons[count // 4: count // 3, 1] = polygons[count // 4: count // 3, 0]  # a repeated vertex
    return polygons + centres[:, None, :]


@pytest.mark.parametrize("vertices", [3, 4, 9, 160])
def test_shrinking_polygons_together_gives_each_the_bits_it_gets_alone(vertices: int) -> None:
    rng = np.random.default_rng(vertices)
    polygons = random_polygons(rng, rng.uniform(-300, 300, (200, 2)), vertices, 40.0)
    together = shrink_polygons(polygons, AA_SPREAD)
    for polygon, shrunk in zip(polygons, together):
        assert shrink_polygons(polygon[None], AA_SPREAD)[0].tobytes() == shrunk.tobytes()


def test_polygons_off_the_canvas_are_left_out_without_changing_a_pixel() -> None:
    rng = np.random.default_rng(1)
    canvas = np.full((96, 128, 3), 40, dtype=np.uint8)
    height, width = canvas.shape[:2]
    # quads from well inside the canvas to beyond the margin past which they are left out, drawn in one call
    centres = rng.uniform(-OFF_CANVAS - 40, OFF_CANVAS + 40, (600, 2)) + rng.integers(0, 2, (600, 2)) * (width, height)
    quads = random_polygons(rng, centres, 4, 20.0)
    assert sum(q is None for q in fixed_polygons(quads, canvas.shape)) > 100
    drawn = canvas.copy()
    fill_exact(drawn, quads, (220, 180, 90))
    every = canvas.copy()
    fixed = np.round(shrink_polygons(quads, AA_SPREAD) * SCALE).astype(np.int32)
    cv2.fillPoly(every, list(fixed), (220, 180, 90), cv2.LINE_AA, SHIFT)
    assert (every != canvas).any()
    np.testing.assert_array_equal(drawn, every)
