"""The contracts between the stages: dataset → corruption → [RoI] → detector → tracker.

Every plugin is a class registered under an entry point. It carries its defaults as a
dataclass `Config` (a subclass of PluginConfig) and is built as `cls(config)`. The core only
knows these base classes, never a plugin module.

Everything the framework calls on a plugin is declared here: the methods of the base classes
(abstract where a plugin must write its own), and small protocols for the optional abilities
(`HasWeights`, `TrainableRoi`). The registry checks a plugin against them when it loads it
(benchbench.core.plugin_check).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, ClassVar, Iterator, Literal, Protocol, Sequence, runtime_checkable

import numpy as np

from benchbench.core.camera import FPS
from benchbench.core.images import Box, Frame
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, between, found


@dataclass
class PluginConfig:
    """Fields every plugin config has; `name` is filled in by the registry with the entry-point name."""

    name: str = ""

    def check(self) -> list[ConfigProblem]:
        """The values of this config outside their ranges (keys relative to the plugin's node)."""
        # cooperative: a config mixing in another dataclass with its own check() (PlausibilityConfig) gets both
        inherited = getattr(super(), "check", None)
        return inherited() if inherited is not None else []


class Plugin(ABC):
    """Base of every plugin: holds its resolved config."""

    Config: ClassVar[type[PluginConfig]] = PluginConfig

    def __init__(self, config: PluginConfig) -> None:
        self.config = config

    def fingerprint(self) -> str:
        """Content hash of what this plugin brings beyond its config (data, weights); '' if nothing."""
        return ""


# --- dataset ---------------------------------------------------------------------------------

@dataclass
class SampleMeta:
    """Where a sample comes from and how to measure on it."""

    source: str
    mm_per_px: float
    sequence: str | None = None
    frame: int = 0
    time_s: float = 0.0
    fps: float | None = None
    roi_box: tuple[int, int, int, int] | None = None
    """(x, y, w, h) of the RoI in the full frame, where the dataset knows it."""
    corner_case: str | None = None
    """Label of the marked corner-case interval this frame lies in (sequences), else None."""
    group: str | None = None
    """Stills showing one scene with only the wheel moved (a swing set) share a group; the
    displacement gain of stills is measured within groups."""
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class Sample:
    """One frame with its keypoints (None when unlabelled) and meta."""

    image: Frame
    keypoints: np.ndarray | None
    meta: SampleMeta


class Dataset(Plugin):
    """A finite, ordered source of samples; frames of one sequence come in order."""

    def take(self, count: int) -> None:
        """Only the first `count` samples will be read (a run's limit=): a dataset that makes its data may make
        only those, before its first len() or iteration (default: nothing; the reader stops after `count`)."""

    def wheel_point(self) -> str | None:
        """Where the labels put P_w on the wheel (the point definition, e.g. 'flange_tip'): the `wheel_point` option
        of a dataset that has one; None where the data does not say (a user's labels)."""
        return getattr(self.config, "wheel_point", None)

    @abstractmethod
    def __len__(self) -> int:
        """How many samples iteration yields."""

    @abstractmethod
    def __iter__(self) -> Iterator[Sample]:
        """The samples in order."""


# --- corruption -------------------------------------------------------------------------------

@dataclass
class CorruptionConfig(PluginConfig):
    """Defaults shared by corruptions: the severity 1..5 of ImageNet-C."""

    severity: int = 3
    """The severity a run passes to every call (`corruption.severity`); a corruption applies the call's."""

    def check(self) -> list[ConfigProblem]:
        """Severity 1..5 for every corruption, third-party ones included, before any image is corrupted."""
        return [*super().check(), *found(between("severity", self.severity, 1, 5, integer=True))]


class Corruption(Plugin):
    """(image, severity, rng, keypoints) -> (image, keypoints); photometric ones keep the keypoints.

    The severity is the call's, the one source: a run passes its `corruption.severity`, the training
    augmentation one it draws per step; a corruption never reads `config.severity` itself.
    """

    Config: ClassVar[type[PluginConfig]] = CorruptionConfig
    geometric: ClassVar[bool] = False
    """True where the corruption moves keypoints (flip, rotation, perspective, crop)."""

    @abstractmethod
    def __call__(
        self,
        image: np.ndarray,
        severity: int,
        rng: np.random.Generator,
        keypoints: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The corrupted image (a new H×W×3 uint8 array, or the input where nothing changes) and its keypoints."""


# --- RoI calibration --------------------------------------------------------------------------

@dataclass
class RoiConfig(PluginConfig):
    """Defaults shared by RoI locators."""

    calibration_frames: int = 1
    """How many first frames of a sequence the runner passes to calibrate()."""

    def check(self) -> list[ConfigProblem]:
        """At least one calibration frame."""
        return [*super().check(), *found(at_least("calibration_frames", self.calibration_frames, 1, integer=True))]


class RoiLocator(Plugin):
    """Finds the wheel–rail contact area on full frames and gives the crop box the detector sees."""

    Config: ClassVar[type[PluginConfig]] = RoiConfig

    def calibrate(self, samples: Sequence[Sample]) -> None:
        """Learn what is needed from the first samples of a sequence (default: nothing)."""

    @abstractmethod
    def box(self, sample: Sample) -> Box:
        """The RoI box of one full-frame sample."""


@runtime_checkable
class TrainableRoi(Protocol):
    """A RoI locator whose network `python -m benchbench.train.roi` trains (yolov3_tiny)."""

    def use_network(self, network: Any, anchors: Any) -> None:
        """Locate with a network in memory (the one being trained) instead of loading weights."""

    def box_from_resized(self, image: np.ndarray, wh: tuple[float, float]) -> Box:
        """The crop box of a frame of size wh (width, height), given as the network's resized input image."""

    def weights_path(self) -> Path:
        """The weights file the locator loads, where the trainer writes its best weights by default."""


# --- detector --------------------------------------------------------------------------------

class Detector(Plugin):
    """predict(images N×H×W×3 uint8 RGB) -> N×3×2 float32 points in pixels of those images."""

    input_size: ClassVar[tuple[int, int] | None] = None
    """(width, height) the detector works at (images of other sizes are resized); None: any size."""
    fit_split: ClassVar[str | None] = None
    """The dataset split the runner passes to fit() before predicting; None: fit() is not called."""

    def fit(self, samples: Sequence[Sample]) -> None:
        """Take what the detector needs from labelled training samples (default: nothing).

        The runner calls it with the dataset's `fit_split` split where the detector class sets
        `fit_split` (e.g. "train") and the dataset has splits.
        """

    def fit_count(self) -> int | None:
        """The most training samples fit() takes, the split's first ones, so that the runner reads (and a generated
        dataset makes) only those; None (the default): the whole split."""
        return None

    def begin_sequence(self, samples: Sequence[Sample]) -> None:
        """Calibrate on the first (RoI-cropped) frames of a sequence before its frames are predicted (default: nothing)."""

    @abstractmethod
    def predict(self, images: np.ndarray) -> np.ndarray:
        """N×H×W×3 uint8 RGB images -> N×3×2 float32 points in their pixels; NaN: a miss."""

    def complexity(self) -> dict[str, float]:
        """params / macs / flops per image of a detector without a network; empty where not applicable.

        A LearnedDetector's are counted on its network (benchbench.nn.complexity.detector_complexity).
        """
        return {}


class MissingWeights(RuntimeError):
    """A learned detector asked for without any weights; the message says how to train it."""


@dataclass(frozen=True)
class WeightsCard:
    """What a weights file is: where it lies, its content hash, the input it takes and the data it was trained on."""

    path: Path
    fingerprint: str
    """sha256 of the file (64 hex characters)."""
    plugin: str
    """The plugin the weights were trained for."""
    input_size: tuple[int, int]
    """(width, height) of the network's input."""
    normalisation: tuple[tuple[float, ...], tuple[float, ...]] | None
    """Per-channel RGB (mean, std) of the input, on images scaled to [0, 1]; None: the images scaled to [0, 1] only."""
    training_data: dict[str, Any]
    """The config of the dataset the weights were trained on ({} where the checkpoint does not say)."""
    wheel_point: str | None
    """Where P_w lay on the wheel in that data (its point definition); None where not known."""


@runtime_checkable
class HasWeights(Protocol):
    """A plugin loaded from a weights file (a learned detector, the patch refiner, the yolov3_tiny RoI)."""

    def weights_card(self) -> WeightsCard:
        """The card of the weights it runs."""


class LearnedDetector(Detector):
    """A detector backed by a torch.nn.Module whose forward includes the decoding to points.

    network(): eval-mode module, forward(float32 N×3×H×W from preprocess) -> N×3×2 points in
    input pixels, so an exported graph returns points on every backend.
    """

    input_size: ClassVar[tuple[int, int] | None] = (256, 256)

    @abstractmethod
    def network(self) -> Any:
        """The eval-mode torch.nn.Module: forward(preprocessed input) -> N×3×2 points in input pixels."""

    @abstractmethod
    def preprocess(self, images: np.ndarray) -> np.ndarray:
        """uint8 N×H×W×3 RGB -> float32 N×3×H×W network input."""

    def normalisation(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Per-channel RGB (mean, std) where preprocess is exactly (images / 255 − mean) / std moved to N×3×H×W; else None.

        A backend with an image path (prepare_images) folds a known normalisation into the network
        and takes the uint8 crops; None (the default) keeps preprocess on the host.
        """
        return None


# --- refiner ---------------------------------------------------------------------------------

class Refiner(Plugin):
    """refine(images N×H×W×3 uint8 RGB, points N×3×2) -> N×3×2: the detector's points moved by what the full-resolution crops show.

    It runs right after the detector, on the crops the detector saw; NaN points stay NaN.
    """

    @abstractmethod
    def refine(self, images: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The points (N×3×2 float32) moved by what the crops show; NaN points stay NaN."""

    def complexity(self) -> dict[str, float]:
        """params / macs / flops per image (all three points), added to the detector's; empty where not applicable."""
        return {}


# --- backend ---------------------------------------------------------------------------------

class BackendUnavailable(RuntimeError):
    """This backend cannot run here (no device, package missing); the message says why."""


Predictor = Callable[[np.ndarray], np.ndarray]
"""float32 N×3×H×W network input -> float32 N×3×2 points."""


@dataclass
class ImagePredictor:
    """A detector on a backend in two steps from uint8 N×H×W×3 RGB crops to N×3×2 points: `preprocess`, then `infer`."""

    preprocess: Callable[[np.ndarray], np.ndarray]
    """uint8 crops -> what `infer` takes: the network input, or the crops where the backend normalises them itself."""
    infer: Callable[[np.ndarray], np.ndarray]
    threads: int | None = None
    """The backend's thread count, where it has one."""

    def __call__(self, images: np.ndarray) -> np.ndarray:
        """uint8 N×H×W×3 RGB crops -> float32 N×3×2 points."""
        return np.asarray(self.infer(self.preprocess(images)), dtype=np.float32)


class Backend(Plugin):
    """Runs a learned detector's network: pytorch, onnxruntime, tensorrt."""

    @abstractmethod
    def prepare(self, detector: LearnedDetector) -> Predictor:
        """A function running the detector's network on this backend; raises BackendUnavailable."""

    def prepare_images(self, detector: LearnedDetector) -> ImagePredictor:
        """The detector on this backend from uint8 crops, as the runner calls it: detector.preprocess, then prepare()'s predictor.

        A backend that can take the crops itself (the detector's normalisation in its graph) overrides this.
        """
        predictor = self.prepare(detector)
        return ImagePredictor(detector.preprocess, predictor, getattr(predictor, "threads", None))


# --- tracker ---------------------------------------------------------------------------------

Verdict = Literal["accepted", "corrected", "inherited"]
VERDICTS: tuple[str, ...] = ("accepted", "corrected", "inherited")


@dataclass
class Calibration:
    """What a tracker knows of a sequence before its first frame; a tracker takes its reference points from the
    sequence's first finite detection."""

    mm_per_px: float
    fps: float = FPS


@dataclass
class TrackStep:
    """A tracker's answer for one frame."""

    points: np.ndarray
    verdict: Verdict
    fired_rules: tuple[str, ...] = ()


class Tracker(Plugin):
    """reset(calibration) once per sequence, then update(points, t) per frame."""

    wants_frames: ClassVar[bool] = False
    """True where the tracker also sees each frame: the runner then calls update(points, t, frame=image), the image
    (H×W×3 uint8 RGB) the points are in pixels of — the RoI crop the detector saw."""

    @abstractmethod
    def reset(self, calibration: Calibration) -> None:
        """Start a sequence."""

    @abstractmethod
    def update(self, points: np.ndarray, t: float) -> TrackStep:
        """The tracked points of one frame (3×2 in pixels, t in seconds) with the verdict and the rules that fired."""
