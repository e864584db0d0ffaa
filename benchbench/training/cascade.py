"""A detector's own points on a training split, the patch centres a cascade's second stage learns from.

A refiner trained only from truths moved by a uniform offset learns that its patch centre says
nothing within that offset, so it throws away what a good detector knows. Trained from the
detector's points, whose errors depend on the image as they do at test time, it learns how far to
trust them. The points are predicted once per detector weights and split (a learned detector's on
ONNX Runtime fp32, the fastest exact backend on a CPU), and kept in the cache.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from benchbench.core.config import build_plugin
from benchbench.core.contracts import LearnedDetector
from benchbench.core.hashing import key_of
from benchbench.core.paths import cache_dir
from benchbench.core.problems import ConfigError, ConfigProblem
from benchbench.training.splits import Split

CHUNK = 256
"""Crops per predict call while the points are computed (the detector batches within it)."""


def cascade_file(detector_fingerprint: str, split_fingerprint: str) -> Path:
    """Where a detector's points on a split are kept."""
    return cache_dir() / "train" / "cascade" / f"{key_of([detector_fingerprint, split_fingerprint])}.npy"


def detector_points(detector: str, split: Split) -> np.ndarray:
    """float32 N×3×2 points of the detector plugin `detector` (shipped or trained weights) on the split's crops."""
    plugin = build_plugin("detector", {"name": detector})
    if plugin.fit_split is not None:
        raise ConfigError([ConfigProblem("cascade", detector, "detectors that predict as they are built (learned "
                                         "ones), not one fitted on a split at run time")])
    path = cascade_file(plugin.fingerprint(), split.fingerprint)
    if path.is_file():
        points = np.load(path)
        if points.shape == split.keypoints.shape:
            return points
    predict = (build_plugin("backend", {"name": "onnxruntime"}).prepare_images(plugin)
               if isinstance(plugin, LearnedDetector) else plugin.predict)
    chunks = [predict(split.images[start : start + CHUNK])
              for start in tqdm(range(0, len(split.images), CHUNK), desc=f"{detector} points", unit="chunk", leave=False)]
    points = np.concatenate(chunks).astype(np.float32)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial.npy")
    np.save(partial, points)
    partial.replace(path)
    return points


def cascade_centres(truth: np.ndarray, detected: np.ndarray, reach: float, jitter: float,
                    rng: np.random.Generator) -> np.ndarray:
    """The detector's points moved by up to ±jitter px; where one is NaN or farther than `reach` px (x or y)
    from the truth, the truth moved by up to ±reach instead (N×3×2 each)."""
    off = np.abs(detected - truth).max(axis=-1, keepdims=True)
    usable = np.isfinite(off) & (off <= reach)
    near = detected + rng.uniform(-jitter, jitter, truth.shape)
    fallback = truth + rng.uniform(-reach, reach, truth.shape)
    return np.where(usable, near, fallback).astype(np.float32)
