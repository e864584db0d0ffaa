"""Whether a learned detector is scored on the points it was trained to find."""

from __future__ import annotations

from benchbench.core.contracts import Dataset, Detector, HasWeights


def trained_wheel_point(detector: Detector) -> str | None:
    """Where P_w lay on the wheel in the data a detector's weights were trained on; None if not known."""
    return detector.weights_card().wheel_point if isinstance(detector, HasWeights) else None


def wheel_point_warning(detector: Detector, dataset: Dataset) -> str | None:
    """A warning where the data labels P_w at another point of the wheel than the detector was trained on."""
    scored = dataset.wheel_point()
    trained = trained_wheel_point(detector)
    if scored is None or trained is None or scored == trained:
        return None
    return (f"detector {detector.config.name!r} was trained with P_w on the {trained} (its checkpoint's training "
            f"data), but dataset.wheel_point={scored}: its P_w, and so D, are scored against another point")
