"""Drawing whole random scenes: parts from params, the camera redrawn until it sees the points."""

from __future__ import annotations

import dataclasses

import numpy as np

from benchbench.data.synthetic.camera import build_camera
from benchbench.data.synthetic.geometry import keypoints_3d
from benchbench.data.synthetic.params import (
    BACKGROUNDS, SceneParams, sample_camera, sample_light, sample_rail, sample_wheel,
)
from benchbench.data.synthetic.visibility import points_in_view

MAX_CAMERA_TRIES = 200


def sample_scene(
    rng: np.random.Generator,
    mm_per_px_range: tuple[float, float] = (0.6, 1.0),
    backgrounds: tuple[str, ...] = BACKGROUNDS,
    size: tuple[int, int] = (1920, 1080),
) -> SceneParams:
    """One random scene: background kind, wheel and rail wear, light, and a camera that sees the points.

    A camera too low or too close behind the wheel would see the wheel's own rim in front of the
    contact; such poses are drawn again. The points must be seen with the wheel at either end of
    its play, so the same scene can be rendered anywhere in it (swing sets).
    """
    seed = int(rng.integers(0, 2**31 - 1))
    background = str(backgrounds[int(rng.integers(len(backgrounds)))])
    rail, wheel, light = sample_rail(rng), sample_wheel(rng), sample_light(rng, size)
    scale_point = keypoints_3d(rail, wheel)[1]
    for _ in range(MAX_CAMERA_TRIES):
        camera = sample_camera(rng, mm_per_px_range, size)
        built = build_camera(camera, scale_point)
        if all(points_in_view(built, rail, dataclasses.replace(wheel, clearance=c)) for c in (0.0, wheel.play)):
            break
    else:
        raise RuntimeError(f"no camera pose out of {MAX_CAMERA_TRIES} sees the points; check the camera ranges")
    return SceneParams(seed=seed, background=background, camera=camera, rail=rail, wheel=wheel, light=light)
