"""A full-frame sample cut to its RoI box: the crop the detector sees, its points in crop pixels."""

from __future__ import annotations

from benchbench.core.contracts import RoiLocator, Sample
from benchbench.core.images import Box, crop_image
from benchbench.core.keypoints import crop_offset


def crop_sample(sample: Sample, roi: RoiLocator) -> tuple[Sample, Box]:
    """The RoI crop of a full-frame sample, its keypoints in crop pixels, and the box used."""
    x, y, w, h = (int(v) for v in roi.box(sample))
    height, width = sample.image.shape[:2]
    if x < 0 or y < 0 or x + w > width or y + h > height:
        raise ValueError(f"RoI box {(x, y, w, h)} of {sample.meta.source} lies outside the {width}×{height} frame")
    keypoints = None if sample.keypoints is None else crop_offset(sample.keypoints, (x, y))
    return Sample(image=crop_image(sample.image, (x, y, w, h)), keypoints=keypoints, meta=sample.meta), (x, y, w, h)
