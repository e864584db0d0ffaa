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
    # checked as float32, what the metrics get: a float64 1e300 is finite but becomes infinite
    with np.errstate(over="ignore"):
        single = points.astype(np.float32, copy=False)
    if np.isinf(single).any():
        raise ContractViolation(f"{who} returned infinite points (or beyond float32's range); expected {expected} "
                                "(NaN for a point not found)")
    return single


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
    if (not isinstance(out_keypoints, np.ndarray) or out_keypoints.shape != keypoints.shape
            or out_keypoints.dtype.kind not in "fiu"):
        raise ContractViolation(f"{who} returned keypoints as a {describe_array(out_keypoints)}; expected a "
                                f"numeric array of shape {keypoints.shape}, as they were given")
    # a point that was labelled stays labelled: NaN would drop the frame from every accuracy metric
    lost = np.isfinite(keypoints).all(axis=-1) & ~np.isfinite(out_keypoints).all(axis=-1)
    if lost.any():
        raise ContractViolation(f"{who} returned non-finite keypoints for {int(lost.sum())} labelled point(s); "
                                "expected finite keypoints where the input's are finite")
    height, width = image.shape[:2]
    reach = np.array([width, height], dtype=np.float64)
    known = out_keypoints[np.isfinite(out_keypoints).all(axis=-1)].astype(np.float64)
    # a point may leave the image (a warp without keep_inside), but not by more than the image's own size
    if ((known < -reach) | (known > 2 * reach)).any():
        raise ContractViolation(f"{who} returned keypoints more than one image size outside the {width}×{height} "
                                f"image; expected x in [{-width}, {2 * width}], y in [{-height}, {2 * height}]")


def check_step(step: Any, who: str) -> TrackStep:
    """A tracker's answer for one frame; ContractViolation unless a TrackStep with 3×2 points and a verdict of VERDICTS."""
    if not isinstance(step, TrackStep):
        raise ContractViolation(f"{who} returned a {type(step).__name__}; expected a TrackStep")
    if not (isinstance(step.verdict, str) and step.verdict in VERDICTS):
        raise ContractViolation(f"{who} returned verdict {step.verdict!r}; expected one of {', '.join(VERDICTS)}")
    try:
        points = np.asarray(step.points)
    except ValueError:  # nested lists of unequal lengths
        points = step.points
    if not isinstance(points, np.ndarray) or points.shape != (3, 2) or points.dtype.kind != "f":
        raise ContractViolation(f"{who} returned points as a {describe_array(points)}; expected a float array of shape (3, 2)")
    rules = step.fired_rules
    # a string is a sequence of its letters: "rule1" would be written as r;u;l;e;1
    if not (isinstance(rules, (tuple, list)) and all(isinstance(rule, str) for rule in rules)):
        raise ContractViolation(f"{who} returned fired_rules {rules!r}; expected a tuple of rule names (strings)")
    return step
