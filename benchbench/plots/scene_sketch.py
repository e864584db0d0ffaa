"""A quick OpenCV drawing of the wheel flange over the rail head, with its three keypoints.

Not a renderer (the synthetic datasets are): a small image with the edges, textures and flat
regions that corruptions act on, for tests and as a fallback picture.
"""

from __future__ import annotations

import cv2
import numpy as np

from benchbench.core.keypoints import as_keypoints


def sketch_wheel_rail(size: int = 256, seed: int = 0, gauge_side: str = "left") -> tuple[np.ndarray, np.ndarray]:
    """(H×W×3 uint8 RGB image, (3, 2) keypoints P_w, P_r1, P_r2) of a drawn wheel on a rail.

    The rail runs away from the camera (a vertical band); the wheel's flange hangs down on the
    gauge side of the rail head, `gauge_side` of the image.
    """
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, 1.0, (size // 4, size // 4)).astype(np.float32)
    ballast = cv2.resize(noise, (size, size), interpolation=cv2.INTER_CUBIC) * 18 + 95
    image = np.repeat(ballast[..., None], 3, axis=2) * np.array([1.0, 0.95, 0.85], dtype=np.float32)
    for _ in range(size // 2):
        centre = tuple(int(v) for v in rng.integers(0, size, 2))
        axes = tuple(int(v) for v in rng.integers(3, size // 20 + 4, 2))
        grey = float(rng.uniform(60, 160))
        cv2.ellipse(image, centre, axes, float(rng.uniform(0, 180)), 0, 360, (grey, grey * 0.95, grey * 0.9), -1, cv2.LINE_AA)
    head = (int(0.35 * size), int(0.70 * size))
    rail_top = int(0.45 * size)
    web = (int(0.48 * size), int(0.57 * size))
    cv2.rectangle(image, (web[0], rail_top), (web[1], size - 1), (70, 68, 66), -1)
    shine = np.linspace(215, 150, head[1] - head[0], dtype=np.float32)
    image[rail_top : rail_top + int(0.12 * size), head[0] : head[1]] = np.stack([shine, shine * 0.98, shine * 0.95], axis=1)
    wheel_centre = (int(0.62 * size), int(-0.95 * size))
    cv2.circle(image, wheel_centre, int(1.32 * size), (48, 46, 50), -1, cv2.LINE_AA)
    flange_x = head[0] - int(0.06 * size)
    flange_tip = int(0.56 * size)
    flange = np.array([[flange_x - int(0.1 * size), int(0.3 * size)], [flange_x + int(0.05 * size), int(0.3 * size)],
                       [flange_x + int(0.03 * size), flange_tip], [flange_x - int(0.02 * size), flange_tip]], np.int32)
    cv2.fillPoly(image, [flange], (38, 36, 40), cv2.LINE_AA)
    image = np.clip(image + rng.normal(0.0, 3.0, image.shape), 0, 255).astype(np.uint8)
    keypoints = np.array([[flange_x + 0.005 * size, flange_tip], [head[0], rail_top + 0.07 * size],
                          [head[1] - 1, rail_top + 0.07 * size]], dtype=np.float32)
    if gauge_side == "right":
        image = np.ascontiguousarray(image[:, ::-1])
        keypoints[:, 0] = size - 1 - keypoints[:, 0]
    elif gauge_side != "left":
        raise ValueError(f"gauge_side must be 'left' or 'right', got {gauge_side!r}")
    return image, as_keypoints(keypoints)
