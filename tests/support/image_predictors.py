"""Backend variants' image paths for a detector, int8 calibrated on the LabelMe training images."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

from benchbench.core.config import build_plugin
from benchbench.core.contracts import ImagePredictor, LearnedDetector


def image_predictors(detector: LearnedDetector, variants: Mapping[str, Mapping[str, object]],
                     labelme_root: Path, calibration_images: int = 4) -> dict[str, ImagePredictor]:
    """Each variant's backend (a config node by label) prepared once on its image path."""
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"},
                   "images": calibration_images}
    built = {}
    for label, options in variants.items():
        if options.get("precision") == "int8":
            options = {**options, "int8": {"calibration": calibration}}
        built[label] = build_plugin("backend", dict(options)).prepare_images(detector)
    return built
