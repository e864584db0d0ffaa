"""The one shading of the renderer: ambient light, the sun and the LED add up by how a surface faces them."""

from __future__ import annotations

import numpy as np
import pytest

from benchbench.data.synthetic.painter import Painter
from benchbench.data.synthetic.sampling import sample_scene
from benchbench.data.synthetic.scene import build_scene
from benchbench.data.synthetic.shading import AMBIENT, LED, SUN, shade

GREY = np.array([[0.5, 0.5, 0.5]])
EYE = np.array([0.0, 0.0, -1000.0])
SUN_UP = np.array([0.0, 1.0, 0.0])


def test_a_surface_facing_sun_and_camera_gets_every_light_and_one_turned_away_the_ambient_only() -> None:
    origin = np.zeros((1, 3))
    facing_both = shade(GREY, np.array([[0.0, 1.0, -1.0]]), origin, np.zeros(1), SUN_UP, EYE)
    expected = 0.5 * (AMBIENT + SUN * np.sqrt(0.5) + LED * np.sqrt(0.5)) * 255.0
    np.testing.assert_allclose(facing_both[0], expected)
    turned_away = shade(GREY, np.array([[0.0, -1.0, 1.0]]), origin, np.zeros(1), SUN_UP, EYE)
    np.testing.assert_allclose(turned_away[0], 0.5 * AMBIENT * 255.0)


def test_gloss_adds_a_glint_only_where_the_sun_is_mirrored_to_the_camera() -> None:
    normal, point = np.array([[0.0, 1.0, -1.0]]), np.zeros((1, 3))
    matt = shade(GREY, normal, point, np.zeros(1), SUN_UP, EYE)
    glossy = shade(GREY, normal, point, np.ones(1), SUN_UP, EYE)
    assert (glossy[0] > matt[0] + 100).all()
    away = np.array([[1.0, 0.0, 0.0]])
    assert shade(GREY, away, point, np.ones(1), SUN_UP, EYE)[0] == pytest.approx(shade(GREY, away, point, np.zeros(1), SUN_UP, EYE)[0])


def test_a_painter_shades_one_surface_as_a_row_of_many() -> None:
    scene = build_scene(sample_scene(np.random.default_rng(0)))
    painter = Painter(scene, scene.camera, (0, 0, 64, 64), np.zeros((128, 128, 3), np.uint8))
    albedo, normals = np.array([[0.3, 0.4, 0.5], [0.7, 0.2, 0.1]]), np.array([[0.0, 1.0, -0.3], [-1.0, 0.0, 0.0]])
    points, gloss = np.array([[0.0, 0.0, 500.0], [50.0, 20.0, 900.0]]), np.array([0.0, 0.8])
    many = painter.colours(albedo, normals, points, gloss)
    for k in range(2):
        assert painter.colour(albedo[k], normals[k], points[k], float(gloss[k])) == tuple(many[k])
