"""Backend variants' image paths for a detector, int8 calibrated on the LabelMe training images."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import pytest

from benchbench.core.config import build_plugin
from benchbench.core.contracts import BackendUnavailable, ImagePredictor, LearnedDetector


class Prepared(dict):
    """The variants prepared on this machine by label; `unavailable` says, by label, why one cannot run here."""

    def __init__(self) -> None:
        super().__init__()
        self.unavailable: dict[str, str] = {}

    def get_or_skip(self, label: str) -> ImagePredictor:
        """The variant's image path; skips the calling test, with the reason, where this CPU cannot run it."""
        if label in self.unavailable:
            pytest.skip(f"{label}: {self.unavailable[label]}")
        return self[label]


def image_predictors(detector: LearnedDetector, variants: Mapping[str, Mapping[str, object]],
                     labelme_root: Path, calibration_images: int = 4) -> Prepared:
    """Each variant's backend (a config node by label) prepared once on its image path, where this machine can."""
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"},
                   "images": calibration_images}
    built = Prepared()
    for label, options in variants.items():
        if options.get("precision") == "int8":
            options = {**options, "int8": {"calibration": calibration}}
        try:
            built[label] = build_plugin("backend", dict(options)).prepare_images(detector)
        except BackendUnavailable as exc:  # bf16 on a CPU without bf16 kernels, say
            built.unavailable[label] = str(exc)
    return built
