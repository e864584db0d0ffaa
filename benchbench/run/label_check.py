"""Whether a learned detector is scored on the points it was trained to find."""

from __future__ import annotations

from benchbench.core.contracts import Dataset, Detector
from benchbench.data.synthetic.geometry import DEFAULT_WHEEL_POINT

SYNTHETIC_DATASETS: tuple[str, ...] = ("synthetic_stills", "synthetic_sequences")
"""Datasets whose config says where P_w lies on the wheel (`wheel_point`)."""


def trained_wheel_point(detector: Detector) -> str | None:
    """Where P_w lay in the synthetic data a detector's checkpoint was trained on; None if not known."""
    meta = getattr(detector, "checkpoint", None)
    dataset = getattr(meta, "train", {}).get("config", {}).get("dataset", {})
    if dataset.get("name") not in SYNTHETIC_DATASETS:
        return None
    # checkpoints trained before the choice existed were trained on the flange tip
    return str(dataset.get("wheel_point", DEFAULT_WHEEL_POINT))


def wheel_point_warning(detector: Detector, dataset: Dataset) -> str | None:
    """A warning where the data labels P_w at another point of the wheel than the detector was trained on."""
    scored = getattr(dataset.config, "wheel_point", None) if dataset.config.name in SYNTHETIC_DATASETS else None
    trained = trained_wheel_point(detector)
    if scored is None or trained is None or scored == trained:
        return None
    return (f"detector {detector.config.name!r} was trained with P_w on the {trained} (its checkpoint's training "
            f"data), but dataset.wheel_point={scored}: its P_w, and so D, are scored against another point")
