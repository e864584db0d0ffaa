"""The runner's checks of what plugins return against the contracts of benchbench.core.contracts.

A plugin, built-in or third-party, that returns something else than its contract promises
fails the run with a ContractViolation naming the plugin, its distribution and what was wrong,
instead of being scored as if nothing were wrong.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from benchbench.core.contracts import VERDICTS, TrackStep


class ContractViolation(ValueError):
    """A plugin returned something its contract does not allow; the message names the plugin and what."""


def describe_array(value: Any) -> str:
    """'float64 array of shape (4, 2, 3)' or the type of a non-array value."""
    if isinstance(value, np.ndarray):
        return f"{value.dtype} array of shape {value.shape}"
    return type(value).__name__


def checked_points(points: Any, count: int, who: str) -> np.ndarray:
    """A detector's answer for `count` images as float32 count×3×2; ContractViolation unless float, finite or NaN."""
    expected = f"a float array of shape ({count}, 3, 2), one row per image, finite or NaN"
    if not isinstance(points, np.ndarray) or points.dtype.kind != "f":
        raise ContractViolation(f"{who} returned a {describe_array(points)}; expected {expected}")
    if points.shape != (count, 3, 2):
        raise ContractViolation(f"{who} returned shape {points.shape} for {count} images; expected {expected}")
    if np.isinf(points).any():
        raise ContractViolation(f"{who} returned infinite points; expected {expected} (NaN for a point not found)")
    return points.astype(np.float32, copy=False)


def check_corrupted(image: np.ndarray, keypoints: np.ndarray | None, result: Any, who: str) -> None:
    """ContractViolation unless a corruption returned (image of the input's shape and dtype, keypoints of theirs)."""
    if not (isinstance(result, tuple) and len(result) == 2):
        raise ContractViolation(f"{who} returned a {type(result).__name__}; expected a tuple (image, keypoints)")
    out_image, out_keypoints = result
    if not isinstance(out_image, np.ndarray) or out_image.shape != image.shape or out_image.dtype != image.dtype:
        raise ContractViolation(f"{who} returned an image as a {describe_array(out_image)}; expected a "
                                f"{image.dtype} array of shape {image.shape}, as it was given")
    if keypoints is None:
        return
    if not isinstance(out_keypoints, np.ndarray) or out_keypoints.shape != keypoints.shape:
        raise ContractViolation(f"{who} returned keypoints as a {describe_array(out_keypoints)}; expected an "
                                f"array of shape {keypoints.shape}, as they were given")


def check_step(step: Any, who: str) -> TrackStep:
    """A tracker's answer for one frame; ContractViolation unless a TrackStep with 3×2 points and a verdict of VERDICTS."""
    if not isinstance(step, TrackStep):
        raise ContractViolation(f"{who} returned a {type(step).__name__}; expected a TrackStep")
    if step.verdict not in VERDICTS:
        raise ContractViolation(f"{who} returned verdict {step.verdict!r}; expected one of {', '.join(VERDICTS)}")
    points = np.asarray(step.points)
    if points.shape != (3, 2) or points.dtype.kind != "f":
        raise ContractViolation(f"{who} returned points as a {describe_array(points)}; expected a float array of shape (3, 2)")
    return step
