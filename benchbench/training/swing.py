"""The motion term of training: pairs of crops of one swing set (one scene, the wheel at two
positions), and the error of the change of D = x_w − x_r1 between them.

A network that is unsure of P_w lowers a point loss by placing it at a typical distance from the
rail, so that D follows only part of the wheel's motion; the error of D's change within a swing
set is what that costs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from benchbench.core.config import build_plugin
from benchbench.data.augment import Augmenter


@dataclass
class MotionTermOptions:
    """The motion term's options of a training config (`swing_shifts=`, `swing_pairs=`, `swing_weight=`)."""

    swing_shifts: int = 0
    """Wheel positions per scene of the training split's swing sets, whose pairs the motion term adds
    to every step (0: no motion term)."""
    swing_pairs: int = 8
    """Pairs of swing crops per step."""
    swing_weight: float = 1.0
    """Weight of the motion term (L1 of the error of D's change within a pair) beside the point loss."""


@dataclass
class SwingSets:
    """Crops of swing sets in memory, with the index of the set each belongs to."""

    images: np.ndarray
    keypoints: np.ndarray
    sets: np.ndarray
    fingerprint: str


def load_swing(dataset: dict[str, Any], split: str, shifts: int) -> SwingSets:
    """The swing sets of a split (every scene at `shifts` wheel positions) as arrays."""
    data = build_plugin("dataset", {**dataset, "split": split, "swing_shifts": shifts})
    images, points, groups = [], [], []
    for sample in tqdm(data, total=len(data), desc=f"loading swing sets of {split}", unit="img", leave=False):
        images.append(sample.image)
        points.append(sample.keypoints)
        groups.append(sample.meta.group)
    _, sets = np.unique(np.asarray(groups), return_inverse=True)
    return SwingSets(np.stack(images), np.stack(points).astype(np.float32), sets, data.fingerprint())


def pair_index(swing: SwingSets, pairs: int, rng: np.random.Generator) -> np.ndarray:
    """Indices (2·pairs,) of `pairs` random pairs of crops of one swing set: the firsts, then their partners."""
    first = rng.integers(0, len(swing.sets), pairs)
    second = np.array([rng.choice(np.flatnonzero((swing.sets == swing.sets[i]) & (np.arange(len(swing.sets)) != i)))
                       for i in first])
    return np.concatenate([first, second])


def pair_crops(swing: SwingSets, index: np.ndarray, augmenter: Augmenter | None,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The crops and points of `index`, each augmented on its own where an augmenter is given (its truth moved with it)."""
    images, keypoints = swing.images[index], swing.keypoints[index]
    if augmenter is None:
        return images, keypoints
    pairs = [augmenter.apply(image, points, rng) for image, points in zip(images, keypoints)]
    return np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs]).astype(np.float32)


def d_change_error(points: torch.Tensor, truth: torch.Tensor) -> torch.Tensor:
    """Mean |error of D's change| (px) within pairs: points and truth (2·pairs, 3, 2), firsts then partners."""
    pairs = len(points) // 2
    d, d_true = points[:, 0, 0] - points[:, 1, 0], truth[:, 0, 0] - truth[:, 1, 0]
    return ((d[:pairs] - d[pairs:]) - (d_true[:pairs] - d_true[pairs:])).abs().mean()
