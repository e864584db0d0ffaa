"""Labelled dataset splits of 256×256 crops, decoded once into arrays for training and validation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from tqdm import tqdm

from benchbench.core.config import build_plugin
from benchbench.core.hashing import Digest
from benchbench.core.keypoints import CROP_SIZE


@dataclass
class Split:
    """A labelled split preloaded into memory: uint8 images N×H×W×3, keypoints N×3×2, mm/px, hash."""

    images: np.ndarray
    keypoints: np.ndarray
    mm_per_px: np.ndarray
    fingerprint: str


def load_split(dataset: Mapping[str, Any], split: str, limit: int = 0) -> Split:
    """Decode a dataset split once into arrays (epochs then never touch the files again)."""
    data = build_plugin("dataset", {**dataset, "split": split})
    if limit:
        data.take(limit)
    images, points, scale = [], [], []
    total = min(len(data), limit) if limit else len(data)
    for sample in tqdm(data, total=total, desc=f"loading {split}", unit="img", leave=False):
        if sample.keypoints is None:
            continue
        if sample.image.shape != (CROP_SIZE, CROP_SIZE, 3):
            raise ValueError(f"{sample.meta.source}: training needs {CROP_SIZE}×{CROP_SIZE} RGB crops, got {sample.image.shape}")
        images.append(sample.image)
        points.append(sample.keypoints)
        scale.append(sample.meta.mm_per_px)
        if limit and len(images) >= limit:
            break
    if not images:
        raise ValueError(f"dataset {dataset['name']!r} split {split!r} has no labelled samples")
    stacked = np.stack(images)
    keypoints = np.stack(points).astype(np.float32)
    fingerprint = data.fingerprint() or Digest(stacked.tobytes(), keypoints.tobytes()).hex()
    if limit:
        fingerprint = Digest(f"{fingerprint}:{limit}").hex()
    return Split(stacked, keypoints, np.asarray(scale, dtype=np.float64), fingerprint)


def joint_fingerprint(*fingerprints: str) -> str:
    """The fingerprint of the data of a run made of several parts (splits), in order."""
    return Digest(":".join(fingerprints)).hex()
