"""Where a scene in a pose puts things in the frame: the posed camera, the exact points and the lateral scale."""

from __future__ import annotations

import cv2
import numpy as np

from benchbench.data.synthetic.camera import Camera
from benchbench.data.synthetic.geometry import DEFAULT_WHEEL_POINT, keypoints_3d
from benchbench.data.synthetic.scene import Pose, Scene


def _rotation(tilt: tuple[float, float, float]) -> np.ndarray:
    """Rotation matrix of small angles about the camera x, y, z axes."""
    return cv2.Rodrigues(np.asarray(tilt, dtype=np.float64))[0]


def pose_camera(scene: Scene, pose: Pose) -> Camera:
    """The scene's camera moved by the pose: it rides with the wheel, plus vibration."""
    base = scene.camera
    shift = np.asarray(pose.camera_shift, dtype=np.float64) + np.array([pose.wheel_dx, 0.0, 0.0])
    return Camera(K=base.K, R=_rotation(pose.camera_tilt) @ base.R, C=base.C + shift, width=base.width, height=base.height)


def frame_keypoints(scene: Scene, pose: Pose | None = None, wheel_point: str = DEFAULT_WHEEL_POINT) -> np.ndarray:
    """Exact P_w, P_r1, P_r2 (3, 2) float32 in full-frame pixels for a pose."""
    pose = pose or Pose()
    points = keypoints_3d(scene.params.rail, scene.params.wheel, pose.wheel_dx, pose.wheel_dy, wheel_point)
    return pose_camera(scene, pose).project(points).astype(np.float32)


def lateral_mm_per_px(scene: Scene, pose: Pose | None = None) -> float:
    """Millimetres per pixel along the track's lateral axis at P_r1: the scale for D in the full frame.

    It differs a little from depth / focal where the camera looks at the points obliquely. Rounded to
    float32, as the keypoints are: the last bits of a float64 projection differ between the BLAS
    kernels of different CPUs (OpenBLAS's Haswell and SkylakeX ones), and the labels may not.
    """
    pose = pose or Pose()
    p = scene.params
    points = keypoints_3d(p.rail, p.wheel, pose.wheel_dx, pose.wheel_dy)[1]
    step = np.array([[0.5, 0.0, 0.0]])
    x = pose_camera(scene, pose).project(np.concatenate([points - step, points + step]))[:, 0]
    return float(np.float32(1.0 / abs(x[1] - x[0])))
