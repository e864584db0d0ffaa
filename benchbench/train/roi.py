"""Train YOLOv3-tiny (Tab. 1) for RoI calibration on full frames: `python -m benchbench.train.roi`.

The training frames (a dataset plugin giving full 1920×1080 frames with keypoints, by default
synthetic_stills with kind=full) are resized to 416×416 once and cached as one array. The target
box is the contact area spanned by the three ground-truth points (plus a margin). Adam, a few
epochs, bf16 autocast on CPU; a checkpoint after every epoch (resumed when the same run is started
again); the best epoch on the validation split (RoI hit rate) is exported in fp16 as the shipped
weights. The run folder holds last.pt and best.pt in the checkpoint format detectors use
(benchbench.train.epochs). Overrides are key=value pairs, e.g. `python -m benchbench.train.roi epochs=20 batch=8`.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from omegaconf import OmegaConf
from tqdm import tqdm

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Sample
from benchbench.core.paths import atomic_path, cache_dir
from benchbench.metrics.roi import roi_hit_rate
from benchbench.nn.checkpoints import CheckpointMeta, export_weights
from benchbench.nn.cpu import training_bf16
from benchbench.train.epochs import check_same_options, check_same_run, read_resume, save_epoch
from benchbench.nn.yolov3_tiny import DEFAULT_ANCHORS, INPUT_SIZE, YoloV3Tiny, resize_frame, yolo_loss

@dataclass
class TrainRoiConfig:
    """Everything a RoI training run depends on."""

    roi: str = "yolov3_tiny"
    dataset: dict[str, Any] = field(default_factory=lambda: {"name": "synthetic_stills", "kind": "full"})
    """Dataset plugin config without the split; train_split/val_split are added."""
    train_split: str = "train"
    val_split: str = "val"
    epochs: int = 12
    batch: int = 8
    lr: float = 1e-3
    weight_decay: float = 5e-4
    seed: int = 0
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
    threads: int = 0
    """torch threads (0: torch's default)."""
    run_dir: str = ""
    """Checkpoints; default <cache>/train_roi/<roi>."""
    export: str = ""
    """Where the best epoch's fp16 weights go; empty: the RoI plugin's shipped weights file."""
    crop_size: int = 256
    max_epochs_without_gain: int = 100
    """Stop when the validation hit rate has not improved for this many epochs."""
    resume: bool = True
    """Continue from <run_dir>/last.pt where it exists (made with the same options and data)."""


def contact_box(keypoints: np.ndarray, margin: float) -> np.ndarray:
    """(cx, cy, w, h) in full-frame pixels of the area the three points span, grown by `margin`."""
    lo, hi = keypoints.min(axis=0) - margin, keypoints.max(axis=0) + margin
    return np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[0] - lo[0], hi[1] - lo[1]], dtype=np.float32)


def frames_to_arrays(samples: list[Sample] | Any, size: int = INPUT_SIZE) -> dict[str, np.ndarray]:
    """Resized images, keypoints (full-frame px) and frame sizes of labelled full-frame samples."""
    images, points, sizes = [], [], []
    for sample in tqdm(samples, desc="resizing frames", unit="frame", leave=False):
        if sample.keypoints is None:
            continue
        images.append(resize_frame(sample.image, size))
        points.append(np.asarray(sample.keypoints, dtype=np.float32))
        sizes.append(sample.image.shape[:2][::-1])
    return {"images": np.stack(images), "keypoints": np.stack(points), "frame_wh": np.asarray(sizes, np.float32)}


def cached_split(config: TrainRoiConfig, split: str) -> dict[str, np.ndarray]:
    """One split of the dataset as 416×416 arrays, generated once and cached by its config and content."""
    dataset = build_plugin("dataset", {**config.dataset, "split": split})
    key = hashlib.sha256(
        json.dumps({"dataset": OmegaConf.to_container(OmegaConf.structured(dataset.config)), "fp": dataset.fingerprint(),
                    "size": INPUT_SIZE}, sort_keys=True, default=str).encode()
    ).hexdigest()[:16]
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
    images: np.ndarray, boxes: np.ndarray, config: TrainRoiConfig, rng: np.random.Generator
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


def yolo_input(images: np.ndarray) -> torch.Tensor:
    """uint8 N×S×S×3 -> float32 N×3×S×S in 0..1."""
    return torch.from_numpy(np.ascontiguousarray(images.transpose(0, 3, 1, 2))).float().div_(255.0)


def hit_rate_on(model: YoloV3Tiny, anchors: torch.Tensor, arrays: dict[str, np.ndarray], config: TrainRoiConfig) -> float:
    """RoI hit rate of the model on cached frames (256×256 crop centred on the best box)."""
    locator = build_plugin("roi", {"name": config.roi, "crop_size": config.crop_size})
    locator.use_network(model, anchors)
    boxes = [locator.box_from_resized(img, tuple(wh)) for img, wh in zip(arrays["images"], arrays["frame_wh"])]
    return roi_hit_rate(arrays["keypoints"], np.asarray(boxes))


def export_path(config: TrainRoiConfig) -> Path:
    """Where the best weights go: config.export, else the file the RoI plugin loads by default."""
    return Path(config.export) if config.export else build_plugin("roi", {"name": config.roi}).weights_path()


def arrays_fingerprint(*splits: dict[str, np.ndarray]) -> str:
    """Content hash of the training and validation frames and their points."""
    digest = hashlib.sha256()
    for arrays in splits:
        for name in ("images", "keypoints", "frame_wh"):
            digest.update(np.ascontiguousarray(arrays[name]).tobytes())
    return digest.hexdigest()


def options(config: TrainRoiConfig) -> dict[str, Any]:
    """The options that decide what a run trains (not where it writes or whether it resumes)."""
    return {k: v for k, v in asdict(config).items() if k not in ("run_dir", "export", "resume", "threads")}


def train(config: TrainRoiConfig) -> dict[str, Any]:
    """Train (resuming a checkpoint of the same run if there is one); returns the best epoch's figures."""
    program = "benchbench.train.roi"
    if config.threads:
        torch.set_num_threads(config.threads)
    run_dir = Path(config.run_dir) if config.run_dir else cache_dir() / "train_roi" / config.roi
    run_dir.mkdir(parents=True, exist_ok=True)
    payload = read_resume(run_dir, program) if config.resume else None
    train_arrays = cached_split(config, config.train_split)
    val_arrays = cached_split(config, config.val_split)
    data_fingerprint = arrays_fingerprint(train_arrays, val_arrays)
    train_boxes = targets_416(train_arrays, config.box_margin_px)
    torch.manual_seed(config.seed)
    model = YoloV3Tiny().to(memory_format=torch.channels_last)
    anchors = torch.tensor(DEFAULT_ANCHORS, dtype=torch.float32)
    optimizer = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    steps_per_epoch = int(np.ceil(len(train_boxes) / config.batch))
    scheduler = torch.optim.lr_scheduler.OneCycleLR(
        optimizer, max_lr=config.lr, total_steps=config.epochs * steps_per_epoch, pct_start=0.15
    )
    state: dict[str, Any] = {"epoch": 0, "best": -1.0, "best_epoch": -1, "history": []}
    if payload is not None:
        check_same_run(payload, run_dir, program, config.roi, data_fingerprint)
        # the one-cycle schedule is fixed by epochs and batch: another schedule cannot continue this one
        check_same_options(payload, run_dir, program, options(config))
        model.load_state_dict(payload["state_dict"])
        optimizer.load_state_dict(payload["optimizer"])
        scheduler.load_state_dict(payload["scheduler"])
        state = payload["train_state"]
        print(f"resumed after epoch {state['epoch']} (best val hit rate {state['best']:.4f})")

    def meta_for(epoch: int, hit_rate: float) -> CheckpointMeta:
        return CheckpointMeta(
            plugin=config.roi, axis="roi", network_class="", input_shape=(3, INPUT_SIZE, INPUT_SIZE),
            config={"anchors": anchors.tolist()}, data_fingerprint=data_fingerprint, epochs=epoch,
            val_metrics={"val_hit_rate": hit_rate},
            train={"command": f"python -m {program}", "config": asdict(config), "options": options(config)},
        )

    bf16 = training_bf16(config.bf16, program)
    for epoch in range(state["epoch"], config.epochs):
        model.train()
        rng = np.random.default_rng([config.seed, epoch])
        order = rng.permutation(len(train_boxes))
        losses = []
        for start in tqdm(range(0, len(order), config.batch), desc=f"epoch {epoch + 1}/{config.epochs}", leave=False):
            index = order[start : start + config.batch]
            images, boxes = augment(train_arrays["images"][index], train_boxes[index], config, rng)
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                heads = model(torch.from_numpy(images).to(memory_format=torch.channels_last))
            loss = yolo_loss(heads, torch.from_numpy(boxes), anchors, model.anchor_masks())
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            scheduler.step()
            losses.append(loss.item())
        model.eval()
        val = hit_rate_on(model, anchors, val_arrays, config)
        state["epoch"] = epoch + 1
        state["history"].append({"epoch": epoch + 1, "loss": float(np.mean(losses)), "val_hit_rate": val})
        print(f"epoch {epoch + 1}: loss {np.mean(losses):.3f}, val hit rate {val:.4f}", flush=True)
        improved = val > state["best"]
        if improved:
            state["best"], state["best_epoch"] = val, epoch + 1
        save_epoch(run_dir, model, meta_for(epoch + 1, val), ["best.pt"] if improved else [], train_state=state,
                   optimizer=optimizer.state_dict(), scheduler=scheduler.state_dict())
        if improved:
            export_weights(run_dir / "best.pt", export_path(config))
        if epoch + 1 - state["best_epoch"] >= config.max_epochs_without_gain:
            break
    return {"best_val_hit_rate": state["best"], "best_epoch": state["best_epoch"], "history": state["history"]}


def parse(argv: list[str] | None = None) -> TrainRoiConfig:
    """Command line (key=value overrides of TrainRoiConfig) -> config."""
    parser = argparse.ArgumentParser(
        prog="python -m benchbench.train.roi",
        description="Train YOLOv3-tiny for RoI calibration on full frames; exports the best epoch (validation "
        "RoI hit rate) as fp16 weights. Resumes from <run_dir>/last.pt when the config is the same.",
        epilog="Keys: " + ", ".join(f"{k} (default {v!r})" for k, v in asdict(TrainRoiConfig()).items()),
    )
    parser.add_argument("overrides", nargs="*", help="key=value, e.g. epochs=20 dataset.seed=3")
    args = parser.parse_args(argv)
    schema = OmegaConf.structured(TrainRoiConfig)
    merged = OmegaConf.merge(schema, OmegaConf.from_dotlist(args.overrides))
    config: TrainRoiConfig = OmegaConf.to_object(merged)  # type: ignore[assignment]
    if config.roi != "yolov3_tiny":
        parser.error(f"only roi=yolov3_tiny is trainable, got roi={config.roi}")
    return config


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    result = train(parse(argv))
    print(json.dumps({k: v for k, v in result.items() if k != "history"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
