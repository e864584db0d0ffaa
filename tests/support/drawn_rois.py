"""Drawn 256×256 wheel–rail RoIs with exact points, for the classical baseline's tests and benchmarks."""

from __future__ import annotations

import cv2
import numpy as np

from benchbench.core.contracts import Sample, SampleMeta

RAIL_WIDTH = 90
"""Rail head width in px (about 70 mm at 0.78 mm/px)."""


def draw_roi(rail_x: float, wheel_dx: float, dy: float, rng: np.random.Generator, size: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """A 256×256 RGB RoI: textured background, bright rail head band, dark wheel with a flange; and its points.

    rail_x: x of the gauge-side rail edge; wheel_dx: flange tip relative to it (lateral displacement);
    dy: vertical shift of the scene (bounce). Drawn at 4× and reduced, so edges are anti-aliased.
    """
    s = 4
    big = size * s
    background = cv2.GaussianBlur(rng.normal(95, 25, (big // 8, big // 8)).astype(np.float32), (0, 0), 1.0)
    image = cv2.resize(background, (big, big), interpolation=cv2.INTER_CUBIC)
    slope = 0.08  # the rail edges lean a little, as in perspective
    rail_top_y = 120 + dy
    y_points = rail_top_y + 18
    corners = lambda x0, x1: np.array([[x0 - slope * (0 - y_points), 0], [x1 - slope * (0 - y_points), 0],
                                       [x1 - slope * (size - y_points), size], [x0 - slope * (size - y_points), size]])
    rail = corners(rail_x, rail_x + RAIL_WIDTH)
    cv2.fillPoly(image, [np.round(rail * s).astype(np.int32)], 205.0)
    flange_x, flange_y = rail_x + wheel_dx, rail_top_y + 6
    wheel_centre = (flange_x + 70, flange_y - 190)
    cv2.circle(image, (round(wheel_centre[0] * s), round(wheel_centre[1] * s)), 180 * s, 45.0, -1)
    flange = np.array([[flange_x - 22, flange_y - 60], [flange_x + 60, flange_y - 60], [flange_x + 30, flange_y - 8],
                       [flange_x + 4, flange_y], [flange_x - 2, flange_y - 4]])
    cv2.fillPoly(image, [np.round(flange * s).astype(np.int32)], 30.0)
    image = cv2.resize(image, (size, size), interpolation=cv2.INTER_AREA)
    image = np.clip(image + rng.normal(0, 4, image.shape), 0, 255).astype(np.uint8)
    # Points of the drawing: the flange tip, and the two rail edges at the height of P_r.
    points = np.array([[flange_x + 4 - 0.5, flange_y - 0.5],
                       [rail_x - 0.5, y_points], [rail_x + RAIL_WIDTH - 0.5, y_points]], dtype=np.float32)
    return np.repeat(image[..., None], 3, axis=2), points


def stills(n: int, seed: int) -> list[Sample]:
    """Labelled drawn stills at random places in the RoI."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        image, points = draw_roi(rng.uniform(60, 110), rng.uniform(2, 14), rng.uniform(-15, 15), rng)
        out.append(Sample(image, points, SampleMeta(source=f"still{i}", mm_per_px=0.78)))
    return out


def sequence(n: int, seed: int) -> list[Sample]:
    """A drawn sequence: the wheel moves laterally on the rail (hunting) and bounces."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        wheel_dx = 8 + 6 * np.sin(i / 5)
        image, points = draw_roi(80 + 3 * np.sin(i / 9), wheel_dx, 4 * np.sin(i / 3), rng)
        out.append(Sample(image, points, SampleMeta(source=f"seq/{i}", mm_per_px=0.78, sequence="seq", frame=i)))
    return out
