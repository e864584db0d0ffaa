"""RoI calibration by YOLOv3-tiny (Sect. 3.1, Tab. 1): find the wheel–rail contact area, centre the crop on it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import torch

from benchbench.core.contracts import Box, RoiConfig, RoiLocator, Sample, WeightsCard
from benchbench.core.hashing import Digest
from benchbench.core.keypoints import CROP_SIZE
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, between, found
from benchbench.nn.checkpoints import checkpoint_meta, load_into, read_checkpoint
from benchbench.nn.weights import weights_card
from benchbench.nn.yolov3_tiny import INPUT_SIZE, YoloV3Tiny, decode, nms, resize_frame
from benchbench_plugins.roi.boxes import centred_box, frame_wh

SHIPPED_WEIGHTS = Path(__file__).resolve().parent / "weights" / "yolov3_tiny.pt"


class YoloV3TinyRoI(RoiLocator):
    """Detects the contact area on 416×416 resized frames (objectness threshold + NMS, best box kept).

    calibrate(first frames) detects on each of them and fixes the 256×256 box centred on the median
    of the detected centres for the whole sequence (the paper calibrates once, off-line); without
    calibration each frame is detected on its own. A frame with no box above the threshold gets the
    best-scoring candidate, so there is always a box.
    """

    @dataclass
    class Config(RoiConfig):
        weights: str = ""
        """fp16/fp32 checkpoint from benchbench.train.roi; '' = the shipped plugins/roi/weights/yolov3_tiny.pt."""
        score_threshold: float = 0.25
        """Objectness × class score below which a candidate is dropped."""
        nms_iou: float = 0.45
        crop_size: int = CROP_SIZE
        calibration_frames: int = 5
        """How many first frames of a sequence calibrate() sees (the runner reads this)."""
        threads: int = 0
        """torch threads (0: torch's default)."""

        def check(self) -> list[ConfigProblem]:
            """Score and overlap thresholds in 0..1, a crop of at least one pixel, 0 or more threads."""
            return [*super().check(), *found(
                between("score_threshold", self.score_threshold, 0, 1), between("nms_iou", self.nms_iou, 0, 1),
                at_least("crop_size", self.crop_size, 1, integer=True), at_least("threads", self.threads, 0, integer=True))]

    def __init__(self, config: "YoloV3TinyRoI.Config") -> None:
        super().__init__(config)
        self.model: YoloV3Tiny | None = None
        self.anchors: torch.Tensor | None = None
        self.fixed: Box | None = None

    def weights_path(self) -> Path:
        """The checkpoint this locator loads (and `python -m benchbench.train.roi` writes by default)."""
        return Path(self.config.weights) if self.config.weights else SHIPPED_WEIGHTS

    def weights_card(self) -> WeightsCard:
        """The card of the weights file: sha256, input size and training data; the frames are scaled to [0, 1] only."""
        path = self.weights_path()
        return weights_card(path, checkpoint_meta(read_checkpoint(path)), None)

    def fingerprint(self) -> str:
        """The weights file's short key (its sha256's first KEY_CHARS characters); '' without a file."""
        path = self.weights_path()
        return Digest().add_file(path).key() if path.exists() else ""

    def use_network(self, model: YoloV3Tiny, anchors: torch.Tensor) -> None:
        """Use a network in memory (e.g. during training) instead of loading weights."""
        self.model, self.anchors = model.eval(), anchors

    def _network(self) -> tuple[YoloV3Tiny, torch.Tensor]:
        if self.model is None:
            path = self.weights_path()
            if not path.exists():
                raise FileNotFoundError(f"yolov3_tiny RoI: no weights at {path}; train with python -m benchbench.train.roi")
            model = YoloV3Tiny()
            meta = load_into(model, path, (3, INPUT_SIZE, INPUT_SIZE))
            self.use_network(model, torch.tensor(meta.config["anchors"], dtype=torch.float32))
        assert self.model is not None and self.anchors is not None
        return self.model, self.anchors

    def detect_resized(self, image_416: np.ndarray) -> np.ndarray:
        """Boxes kept after thresholding and NMS on one 416×416 RGB image: rows (cx, cy, w, h, score), best first."""
        model, anchors = self._network()
        if self.config.threads:
            torch.set_num_threads(self.config.threads)
        x = torch.from_numpy(np.ascontiguousarray(image_416.transpose(2, 0, 1))).float().div_(255.0)[None]
        with torch.no_grad():
            candidates = decode(model(x), anchors, model.anchor_masks(), INPUT_SIZE)[0].numpy()
        kept = nms(candidates, self.config.score_threshold, self.config.nms_iou)
        return kept if len(kept) else candidates[np.argmax(candidates[:, 4])][None]

    def detect(self, image: np.ndarray) -> np.ndarray:
        """Best contact-area box (cx, cy, w, h, score) on a full RGB frame, in full-frame pixels."""
        height, width = image.shape[:2]
        best = self.detect_resized(resize_frame(image, INPUT_SIZE))[0].copy()
        best[[0, 2]] *= width / INPUT_SIZE
        best[[1, 3]] *= height / INPUT_SIZE
        return best

    def box_from_resized(self, image_416: np.ndarray, wh: tuple[float, float]) -> Box:
        """The crop box for a frame of size wh given as its 416×416 resized image."""
        cx, cy = self.detect_resized(image_416)[0, :2] * (np.asarray(wh, dtype=np.float64) / INPUT_SIZE)
        return centred_box(cx, cy, (int(wh[0]), int(wh[1])), self.config.crop_size)

    def calibrate(self, samples: Sequence[Sample]) -> None:
        """Fix the sequence's box on the median detected centre of its first frames."""
        centres = np.stack([self.detect(s.image)[:2] for s in samples[: self.config.calibration_frames]])
        cx, cy = np.median(centres, axis=0)
        self.fixed = centred_box(cx, cy, frame_wh(samples[0]), self.config.crop_size)

    def box(self, sample: Sample) -> Box:
        """The calibrated box, else the box centred on this frame's detection."""
        if self.fixed is not None:
            return self.fixed
        cx, cy = self.detect(sample.image)[:2]
        return centred_box(cx, cy, frame_wh(sample), self.config.crop_size)
