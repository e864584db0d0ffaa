"""RoI from the dataset's ground truth, to score a detector without RoI errors."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from benchbench.core.contracts import Box, RoiConfig, RoiLocator, Sample
from benchbench.core.keypoints import CROP_SIZE
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, found
from benchbench_plugins.roi.boxes import centred_box, frame_wh, keypoint_centre


class GroundTruthRoI(RoiLocator):
    """The box the dataset gives (meta.roi_box, e.g. from a sequence's meta.json), else one centred on the points.

    calibrate(first frames) fixes one box for the whole sequence — the first frame's meta.roi_box,
    else the box centred on the calibration frames' points — so the points move inside the crop as
    the wheel moves. Without calibration (stills) each sample gets its own box. A box centred on a
    frame's own points tells the detector where they are: prefer datasets that give roi_box.
    """

    @dataclass
    class Config(RoiConfig):
        crop_size: int = CROP_SIZE

        def check(self) -> list[ConfigProblem]:
            """A crop of at least one pixel."""
            return [*super().check(), *found(at_least("crop_size", self.crop_size, 1, integer=True))]

    def __init__(self, config: "GroundTruthRoI.Config") -> None:
        super().__init__(config)
        self.fixed: Box | None = None

    def calibrate(self, samples: Sequence[Sample]) -> None:
        """Fix the sequence's box from its first frames' ground truth."""
        first = samples[0]
        if first.meta.roi_box is not None:
            self.fixed = tuple(int(v) for v in first.meta.roi_box)  # type: ignore[assignment]
            return
        labelled = [s.keypoints for s in samples if s.keypoints is not None]
        if not labelled:
            raise ValueError(f"ground_truth RoI: {first.meta.source} has neither meta.roi_box nor keypoints")
        self.fixed = centred_box(*keypoint_centre(np.stack(labelled)), frame_wh(first), self.config.crop_size)

    def box(self, sample: Sample) -> Box:
        """The calibrated box, else this sample's roi_box, else the box centred on its points."""
        if self.fixed is not None:
            return self.fixed
        if sample.meta.roi_box is not None:
            return tuple(int(v) for v in sample.meta.roi_box)  # type: ignore[return-value]
        if sample.keypoints is None:
            raise ValueError(f"ground_truth RoI: {sample.meta.source} has neither meta.roi_box nor keypoints")
        return centred_box(*keypoint_centre(sample.keypoints), frame_wh(sample), self.config.crop_size)
