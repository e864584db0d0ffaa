"""Training YOLOv3-tiny (Tab. 1) for RoI calibration on full frames.

The training frames (a dataset plugin giving full 1920×1080 frames with keypoints, by default
synthetic_stills with kind=full) are resized to 416×416 once and cached as one array. The target
box is the contact area spanned by the three ground-truth points (plus a margin). AdamW with a
one-cycle schedule, bf16 autocast on CPU; the best epoch on the validation split (RoI hit rate) is
exported in fp16 as the RoI plugin's weights.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterator, Sequence

import cv2
import numpy as np
import torch
from omegaconf import OmegaConf
from tqdm import tqdm

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Sample, TrainableRoi
from benchbench.core.hashing import Digest, key_of
from benchbench.core.paths import atomic_path, cache_dir
from benchbench.core.registry import find_plugin
from benchbench.metrics.roi import roi_hit_rate
from benchbench.nn.checkpoints import CheckpointMeta, export_weights
from benchbench.nn.cpu import training_bf16
from benchbench.nn.yolov3_tiny import DEFAULT_ANCHORS, INPUT_SIZE, YoloV3Tiny, resize_frame, yolo_loss
from benchbench.training.epochs import read_resume
from benchbench.training.loop import Run, Selection, Stage, train_loop
from benchbench.training.options import RunOptions
from benchbench.training.overrides import parse_overrides
from benchbench.training.schedule import OneCycle

PROGRAM = "benchbench.train.roi"

SELECTION = Selection("val_hit_rate", higher_is_better=True)
"""The best checkpoint has the highest share of validation frames whose three points fall inside the crop."""



@dataclass
class RoiTrainConfig(RunOptions):
    """Trains YOLOv3-tiny for RoI calibration on full frames; exports the best epoch (validation RoI hit rate)
    as fp16 weights. Resumes from <run_dir>/last.pt when the options are the same."""

    roi: str = "yolov3_tiny"
    """The RoI plugin whose network is trained."""
    dataset: dict[str, Any] = field(default_factory=lambda: {"name": "synthetic_stills", "kind": "full"})
    """Dataset plugin config without the split (full frames with points); train_split/val_split are added."""
    epochs: int = 12
    batch: int = 8
    lr: float = 1e-3
    """The one-cycle schedule's peak learning rate."""
    weight_decay: float = 5e-4
    box_margin_px: float = 24.0
    """Margin in full-frame pixels around the three points' bounding box: the 'contact area' box."""
    shift_px: int = 48
    """Augmentation: random translation of the 416×416 input by up to this many pixels."""
    flip: bool = True
    """Augmentation: random horizontal flip."""
    brightness: float = 0.3
    """Augmentation: random gain in [1 − b, 1 + b]."""
    bf16: bool = True
    """bfloat16 autocast where the CPU has bf16 kernels (elsewhere fp32, said so)."""
    run_dir: str = ""
    """Checkpoints; empty: <cache>/train_roi/<roi>."""
    export: str = ""
    """Where the best epoch's fp16 weights go; empty: the RoI plugin's shipped weights file."""
    crop_size: int = 256
    """Side of the RoI crop the validation hit rate is measured with."""
    max_epochs_without_gain: int = 100
    """Stop when the validation hit rate has not improved for this many epochs."""


def contact_box(keypoints: np.ndarray, margin: float) -> np.ndarray:
    """(cx, cy, w, h) in full-frame pixels of the area the three points span, grown by `margin`."""
    lo, hi = keypoints.min(axis=0) - margin, keypoints.max(axis=0) + margin
    return np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[0] - lo[0], hi[1] - lo[1]], dtype=np.float32)


def frames_to_arrays(samples: Iterator[Sample], size: int = INPUT_SIZE) -> dict[str, np.ndarray]:
    """Resized images, keypoints (full-frame px) and frame sizes of labelled full-frame samples."""
    images, points, sizes = [], [], []
    for sample in tqdm(samples, desc="resizing frames", unit="frame", leave=False):
        if sample.keypoints is None:
            continue
        images.append(resize_frame(sample.image, size))
        points.append(np.asarray(sample.keypoints, dtype=np.float32))
        sizes.append(sample.image.shape[:2][::-1])
    return {"images": np.stack(images), "keypoints": np.stack(points), "frame_wh": np.asarray(sizes, np.float32)}


def cached_split(config: RoiTrainConfig, split: str) -> dict[str, np.ndarray]:
    """One split of the dataset as 416×416 arrays, generated once and cached by its config and content."""
    dataset = build_plugin("dataset", {**config.dataset, "split": split})
    key = key_of({"dataset": OmegaConf.to_container(OmegaConf.structured(dataset.config)),
                  "fp": dataset.fingerprint(), "size": INPUT_SIZE})
    path = cache_dir() / "train_roi" / "frames" / f"{split}_{key}.npz"
    if path.exists():
        with np.load(path) as data:
            return dict(data)
    arrays = frames_to_arrays(iter(dataset))
    with atomic_path(path) as tmp:
        np.savez(tmp, **arrays)
    return arrays


def targets_416(arrays: dict[str, np.ndarray], margin: float) -> np.ndarray:
    """Contact-area boxes (cx, cy, w, h) in pixels of the 416×416 input, one per frame."""
    boxes = np.stack([contact_box(k, margin) for k in arrays["keypoints"]])
    scale = INPUT_SIZE / arrays["frame_wh"]
    return (boxes * np.concatenate([scale, scale], axis=1)).astype(np.float32)


def augment(
    images: np.ndarray, boxes: np.ndarray, config: RoiTrainConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Random shift, flip and gain of a batch; boxes follow. Returns float32 N×3×S×S in 0..1 and boxes."""
    out = np.empty((len(images), 3, INPUT_SIZE, INPUT_SIZE), dtype=np.float32)
    boxes = boxes.copy()
    for i, image in enumerate(images):
        dx, dy = rng.integers(-config.shift_px, config.shift_px + 1, size=2)
        # Keep the box centre inside the image so the target cell exists.
        dx = int(np.clip(dx, 1 - boxes[i, 0], INPUT_SIZE - 2 - boxes[i, 0]))
        dy = int(np.clip(dy, 1 - boxes[i, 1], INPUT_SIZE - 2 - boxes[i, 1]))
        shifted = cv2.warpAffine(image, np.float32([[1, 0, dx], [0, 1, dy]]), (INPUT_SIZE, INPUT_SIZE),
                                 borderMode=cv2.BORDER_REFLECT)
        boxes[i, :2] += (dx, dy)
        if config.flip and rng.random() < 0.5:
            shifted = shifted[:, ::-1]
            boxes[i, 0] = INPUT_SIZE - 1 - boxes[i, 0]
        gain = rng.uniform(1 - config.brightness, 1 + config.brightness)
        out[i] = np.clip(shifted.transpose(2, 0, 1).astype(np.float32) * (gain / 255.0), 0, 1)
    return out, boxes


def trainable_locator(config: RoiTrainConfig) -> TrainableRoi:
    """The RoI plugin validation runs through; SystemExit naming the plugin where it is not a TrainableRoi."""
    locator = build_plugin("roi", {"name": config.roi, "crop_size": config.crop_size})
    if not isinstance(locator, TrainableRoi):
        needed = sorted(name for name, value in vars(TrainableRoi).items() if callable(value) and not name.startswith("_"))
        missing = [name for name in needed if not callable(getattr(locator, name, None))]
        raise SystemExit(f"{PROGRAM}: {find_plugin('roi', config.roi).describe()} is not a trainable RoI: "
                         f"it lacks {', '.join(missing)}")
    return locator


def hit_rate_on(locator: TrainableRoi, model: YoloV3Tiny, anchors: torch.Tensor, arrays: dict[str, np.ndarray]) -> float:
    """RoI hit rate of the model on cached frames (the locator's crop centred on the best box)."""
    locator.use_network(model, anchors)
    boxes = [locator.box_from_resized(img, tuple(wh)) for img, wh in zip(arrays["images"], arrays["frame_wh"])]
    return roi_hit_rate(arrays["keypoints"], np.asarray(boxes))


def arrays_fingerprint(*splits: dict[str, np.ndarray]) -> str:
    """Content hash of the training and validation frames and their points."""
    digest = Digest()
    for arrays in splits:
        for name in ("images", "keypoints", "frame_wh"):
            digest.add(np.ascontiguousarray(arrays[name]).tobytes())
    return digest.hex()


def options(config: RoiTrainConfig) -> dict[str, Any]:
    """The options that decide what a run trains (not where it writes, whether it resumes, how often it saves)."""
    return {k: v for k, v in asdict(config).items() if k not in ("run_dir", "export", "resume", "threads", "checkpoint_s")}


def train(config: RoiTrainConfig) -> dict[str, Any]:
    """Train (resuming a checkpoint of the same run if there is one); returns the best epoch's figures."""
    if config.threads:
        torch.set_num_threads(config.threads)
    locator = trainable_locator(config)
    run_dir = Path(config.run_dir) if config.run_dir else cache_dir() / "train_roi" / config.roi
    run_dir.mkdir(parents=True, exist_ok=True)
    export = Path(config.export) if config.export else locator.weights_path()
    payload = read_resume(run_dir, PROGRAM) if config.resume else None
    train_arrays = cached_split(config, config.train_split)
    val_arrays = cached_split(config, config.val_split)
    data_fingerprint = arrays_fingerprint(train_arrays, val_arrays)
    train_boxes = targets_416(train_arrays, config.box_margin_px)
    torch.manual_seed(config.seed)
    model = YoloV3Tiny().to(memory_format=torch.channels_last)
    anchors = torch.tensor(DEFAULT_ANCHORS, dtype=torch.float32)
    bf16 = training_bf16(config.bf16, PROGRAM)

    def batches(epoch: int, order: list[np.ndarray], first: int) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
        for number, index in enumerate(order, start=first):
            images, boxes = augment(train_arrays["images"][index], train_boxes[index], config,
                                    np.random.default_rng([config.seed, epoch, number]))
            yield torch.from_numpy(images).to(memory_format=torch.channels_last), torch.from_numpy(boxes)

    def loss(batch: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
        images, boxes = batch
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            heads = model(images)
        return yolo_loss(heads, boxes, anchors, model.anchor_masks())

    def validate() -> dict[str, float]:
        model.eval()
        return {SELECTION.metric: hit_rate_on(locator, model, anchors, val_arrays)}

    def fit() -> list[torch.nn.Parameter]:
        model.train()
        return list(model.parameters())

    steps_per_epoch = int(np.ceil(len(train_boxes) / config.batch))
    run = Run(
        program=PROGRAM, label=config.roi, out=run_dir, network=model, plugin=config.roi,
        data_fingerprint=data_fingerprint, samples=len(train_boxes), batch_size=config.batch, batches=batches,
        optimizer=lambda params: torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay),
        # the one-cycle schedule is fixed by epochs and batch: another schedule cannot continue this one (options)
        schedule=lambda optimizer, stage, state: OneCycle(optimizer, config.lr, config.epochs * steps_per_epoch, 0.15,
                                                          state),
        meta=lambda epoch, metrics: CheckpointMeta(
            plugin=config.roi, axis="roi", network_class="", input_shape=(3, INPUT_SIZE, INPUT_SIZE),
            config={"anchors": anchors.tolist()}, data_fingerprint=data_fingerprint, epochs=epoch,
            val_metrics=dict(metrics),
            train={"command": f"python -m {PROGRAM}", "config": asdict(config), "options": options(config)}),
        selection=SELECTION, summary=lambda metrics: f"val hit rate {metrics[SELECTION.metric]:.4f}", seed=config.seed,
        options=options(config), patience=config.max_epochs_without_gain, checkpoint_s=config.checkpoint_s,
        on_best=lambda: export_weights(run_dir / "best.pt", export),
    )
    state = train_loop(run, [Stage("roi", config.epochs, loss, validate, fit)], payload)
    return {"best_val_hit_rate": state["best"]["roi"][SELECTION.metric], "best_epoch": state["best_epoch"]["roi"],
            "history": state["history"]}


def roi_config(args: Sequence[str]) -> RoiTrainConfig:
    """The RoI training config of command-line overrides (KEY=VALUE ...)."""
    return parse_overrides(RoiTrainConfig, args)
