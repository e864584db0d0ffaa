"""Rendered edges lie where the geometry puts them: the 50% crossing of a straight edge, to 0.1 px."""

from __future__ import annotations

import numpy as np
import pytest

from benchbench.data.synthetic.render import downsampled, fill_exact, supersampled, to_subpixels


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
