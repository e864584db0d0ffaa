"""python -m benchbench.train detector=<name> [profile=quick|full] [KEY=VALUE ...]: train a CNN detector.

Adam with a multistep schedule, shuffled batches, corruption augmentation, validation every
epoch keeping the best checkpoint by validation error (never test), resume from the last
checkpoint, seeds. The objective comes from the detector plugin: integral L1 loss on
normalised coordinates, heatmap cross-entropy against Gaussian targets, or BlazePose's two stages.
The config is Hydra's, built from the same ConfigStore nodes as a benchmark run.
"""

from __future__ import annotations

import hashlib
import shlex
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import torch
from omegaconf import MISSING, DictConfig, OmegaConf
from torch import nn
from tqdm import tqdm

from benchbench.data.augment import AugmentConfig, Augmenter, PaperAugmentation
from benchbench.nn.checkpoints import CheckpointMeta, load_into, read_checkpoint
from benchbench.nn.cpu import training_bf16
from benchbench.train.epochs import RESUME_FILE, check_same_run, read_resume, save_epoch
from benchbench.core.config import build_plugin, register_configs
from benchbench.core.keypoints import CROP_SIZE, HEATMAP_STRIDE, pixel_to_cell
from benchbench.metrics.bins import point_metrics
from benchbench.nn.detector import TorchPointDetector, to_input, trained_dir
from benchbench.core.registry import get_plugin_class

SELECTION_METRIC = "err_px_mean.mean3"
"""Validation metric the best checkpoint is chosen on (lower is better): mean x-error of the three points."""


@dataclass
class TrainProfile:
    """How long and how hard to train; `quick` for tests, `full` sized for a 2-core CPU."""

    epochs: int = 10
    milestones: list[float] = field(default_factory=lambda: [0.5, 0.8])
    """Learning-rate drops as fractions of the epochs (the paper's code: 30/60/90 of 100 epochs;
    a short CPU run keeps the high rate longer, since its last 40% at ≤ 1e-5 would be wasted)."""
    gamma: float = 0.1
    lr: float = 1e-3
    batch_size: int = 16
    max_steps: int = 0
    """Stop after this many optimiser steps in all (0: no limit)."""
    train_limit: int = 0
    """Use only the first N training samples (0: all)."""
    val_limit: int = 0
    """Use only the first N validation samples (0: all)."""
    stage2_epochs: int = 10
    """BlazePose: epochs of the regression branch after the heatmap branch's `epochs`."""
    max_minutes: float = 0.0
    """A wall-clock budget of optimisation (0: none). Training stops when it is spent; the
    milestones then fall at fractions of the budget instead of the epochs, and a multi-stage
    objective gives each stage the budget's share of its epochs."""


QUICK = TrainProfile(epochs=3, milestones=[0.67], batch_size=8, max_steps=300, train_limit=64, val_limit=24,
                     stage2_epochs=2)
FULL = TrainProfile()
PAPER = TrainProfile(epochs=100, milestones=[0.3, 0.6, 0.9], stage2_epochs=100)
BUDGET = TrainProfile(epochs=1000, stage2_epochs=1000, max_minutes=8.0)
"""The same CPU time for every network (the comparison of README's learned-detector table)."""


@dataclass
class TrainConfig:
    """Top level of `python -m benchbench.train`."""

    defaults: list[Any] = field(default_factory=lambda: [
        "_self_", {"detector": "lightpointnet"}, {"dataset": "synthetic_stills"}, {"profile": "full"},
    ])
    detector: Any = MISSING
    dataset: Any = MISSING
    profile: TrainProfile = MISSING
    train_split: str = "train"
    val_split: str = "val"
    augment: AugmentConfig = field(default_factory=PaperAugmentation)
    """Training augmentation from the corruption plugins (augment.entries=[]: clean training)."""
    seed: int = 0
    out: str = ""
    """Checkpoint folder; empty: <cache>/train/<detector> (where the detector looks for weights)."""
    resume: bool = True
    """Continue from <out>/last.pt where it exists."""
    init: str = ""
    """Start from this checkpoint's weights (the shipped ones, say) with a fresh optimiser and
    schedule; a network of another class or input shape is refused, except the class a network
    grows from (a LightPointNet checkpoint for lightpointnet_skip). Ignored when resuming."""
    bf16: bool = True
    """bfloat16 autocast for forward and backward where the CPU has bf16 kernels (AVX-512 BF16 / AMX): faster
    there; elsewhere training runs in fp32 and says so."""
    channels_last: bool = True
    threads: int = 0
    """torch threads (0: torch's default)."""
    workers: int = 1
    """Background processes preparing augmented batches (0: augment in the training process)."""
    checkpoint_s: float = 60.0
    """Seconds between the writes of last.pt within an epoch (also written after a run's first step, at
    each epoch's end and on Ctrl-C), so that a stopped run resumes where it was."""
    sigma: float = 2.0
    """Gaussian heatmap target width in heatmap cells (heatmap objectives and the regulariser)."""
    heatmap_weight: float = 1.0
    """Integral objectives: weight of the KL term pulling each softmax heatmap towards a Gaussian
    at the true point (0: the plain integral L1 loss)."""


def store_train_configs() -> None:
    """Put the training schema and its profiles into Hydra's ConfigStore (plugins' nodes too)."""
    from hydra.core.config_store import ConfigStore

    register_configs(warn=False)
    store = ConfigStore.instance()
    store.store(name="benchbench_train", node=TrainConfig)
    store.store(group="profile", name="quick", node=QUICK)
    store.store(group="profile", name="full", node=FULL)
    store.store(group="profile", name="paper", node=PAPER)
    store.store(group="profile", name="budget", node=BUDGET)


def compose_config(overrides: list[str]) -> DictConfig:
    """The resolved training config for command-line style overrides."""
    from hydra import compose, initialize
    from hydra.core.global_hydra import GlobalHydra

    store_train_configs()
    GlobalHydra.instance().clear()
    with initialize(version_base="1.3", config_path=None):
        return compose(config_name="benchbench_train", overrides=overrides)


# --- data -----------------------------------------------------------------------------------

@dataclass
class Split:
    """A labelled split preloaded into memory: uint8 images N×H×W×3, keypoints N×3×2, mm/px, hash."""

    images: np.ndarray
    keypoints: np.ndarray
    mm_per_px: np.ndarray
    fingerprint: str


def load_split(dataset: DictConfig, split: str, limit: int = 0) -> Split:
    """Decode a dataset split once into arrays (epochs then never touch the files again)."""
    node = OmegaConf.merge(dataset, {"split": split})
    data = build_plugin("dataset", node)
    if limit:
        data.take(limit)
    images, points, scale = [], [], []
    total = min(len(data), limit) if limit else len(data)
    for sample in tqdm(data, total=total, desc=f"loading {split}", unit="img", leave=False):
        if sample.keypoints is None:
            continue
        if sample.image.shape != (CROP_SIZE, CROP_SIZE, 3):
            raise ValueError(f"{sample.meta.source}: training needs {CROP_SIZE}×{CROP_SIZE} RGB crops, got {sample.image.shape}")
        images.append(sample.image)
        points.append(sample.keypoints)
        scale.append(sample.meta.mm_per_px)
        if limit and len(images) >= limit:
            break
    if not images:
        raise ValueError(f"dataset {node.name!r} split {split!r} has no labelled samples")
    stacked = np.stack(images)
    keypoints = np.stack(points).astype(np.float32)
    fingerprint = data.fingerprint() or hashlib.sha256(stacked.tobytes() + keypoints.tobytes()).hexdigest()
    if limit:
        fingerprint = hashlib.sha256(f"{fingerprint}:{limit}".encode()).hexdigest()
    return Split(stacked, keypoints, np.asarray(scale, dtype=np.float64), fingerprint)


# --- objectives -----------------------------------------------------------------------------

def gaussian_targets(keypoints: torch.Tensor, size: int, sigma: float) -> torch.Tensor:
    """Heatmap targets (N, 3, size, size): a unit Gaussian of `sigma` cells at each point's cell."""
    cells = torch.as_tensor(np.asarray(pixel_to_cell(keypoints.numpy(), HEATMAP_STRIDE)))
    grid = torch.arange(size, dtype=torch.float32)
    gx = torch.exp(-((grid - cells[..., 0:1]) ** 2) / (2 * sigma**2))
    gy = torch.exp(-((grid - cells[..., 1:2]) ** 2) / (2 * sigma**2))
    return gy[..., :, None] * gx[..., None, :]


@dataclass(frozen=True)
class LossOptions:
    """The objectives' knobs: Gaussian target width and the integral models' heatmap regulariser."""

    sigma: float
    heatmap_weight: float
    """Their defaults are TrainConfig's `sigma` and `heatmap_weight`, the one place they are set."""


def coordinate_l1(points: torch.Tensor, keypoints: torch.Tensor) -> torch.Tensor:
    """L1 between predicted and true points in normalised coordinates (pixels / input size)."""
    return (points.float() - keypoints).abs().mean() / CROP_SIZE


def heatmap_kl(logits: torch.Tensor, keypoints: torch.Tensor, sigma: float) -> torch.Tensor:
    """KL(Gaussian target ‖ softmax over each map), averaged over maps: logits (N, K, H, W), points (N, K, 2) px.

    A softmax over the cells makes a flat map cost log(H·W) ≈ 8.3 nats on 64×64 maps, so the
    peak is what lowers the loss from the first step. An MSE against the same targets rates a
    map of zeros within 0.003 of a perfect one (a σ = 2 Gaussian covers 0.3% of the cells), and
    the maps of the heatmap networks stalled there, flat and without peaks.
    """
    n, k, h, w = logits.shape
    log_prob = torch.log_softmax(logits.float().reshape(n, k, h * w), dim=-1)
    target = gaussian_targets(keypoints, h, sigma).reshape(n, k, h * w)
    target = target / target.sum(dim=-1, keepdim=True).clamp_min(1e-12)
    return (target * (torch.log(target.clamp_min(1e-12)) - log_prob)).sum(dim=-1).mean()


def integral_loss(net: nn.Module, x: torch.Tensor, keypoints: torch.Tensor, options: LossOptions) -> torch.Tensor:
    """Integral L1 loss, plus `heatmap_weight` × heatmap_kl where weighted.

    The regulariser (DSNT, Nibali et al. 2018) gives every cell a gradient from the first step,
    where the L1 term alone only moves the softmax's centre of mass; its optimum is the same point.
    """
    if not options.heatmap_weight:
        return coordinate_l1(net(x), keypoints)
    logits = net.heatmaps(x).float()
    return coordinate_l1(net.decode(logits), keypoints) + options.heatmap_weight * heatmap_kl(logits, keypoints, options.sigma)


def regression_loss(net: nn.Module, x: torch.Tensor, keypoints: torch.Tensor, options: LossOptions) -> torch.Tensor:
    """L1 in normalised coordinates on a network that regresses points directly (no heatmaps)."""
    return coordinate_l1(net(x), keypoints)


def heatmap_loss(net: nn.Module, x: torch.Tensor, keypoints: torch.Tensor, options: LossOptions) -> torch.Tensor:
    """Cross-entropy of each heatmap's softmax against a Gaussian target of `sigma` cells (heatmap_kl).

    The networks still decode by argmax of the raw maps, which the softmax leaves in place.
    """
    return heatmap_kl(net.heatmaps(x), keypoints, options.sigma)


@dataclass
class Stage:
    """One training stage: its loss, what it trains, how it validates, how long."""

    name: str
    loss: Callable[[nn.Module, torch.Tensor, torch.Tensor, LossOptions], torch.Tensor]
    trainable: Callable[[nn.Module], list[nn.Module]]
    frozen: Callable[[nn.Module], list[nn.Module]]
    predict: Callable[[nn.Module, torch.Tensor], torch.Tensor]
    epochs: int


def heatmap_argmax(net: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """Points of a BlazePose heatmap branch, decoded as PoseResNet's (argmax and quarter offset)."""
    from benchbench.nn.decode import ArgmaxDecoder

    return ArgmaxDecoder(quarter_offset=True).to(x.device)(net.heatmaps(x))


def stages_for(objective: str, profile: TrainProfile) -> list[Stage]:
    """The stages of a detector's training objective."""
    whole: Callable[[nn.Module], list[nn.Module]] = lambda net: [net]
    none: Callable[[nn.Module], list[nn.Module]] = lambda net: []
    forward: Callable[[nn.Module, torch.Tensor], torch.Tensor] = lambda net, x: net(x)
    if objective == "integral":
        return [Stage("integral", integral_loss, whole, none, forward, profile.epochs)]
    if objective == "heatmap":
        return [Stage("heatmap", heatmap_loss, whole, none, forward, profile.epochs)]
    if objective == "blazepose":
        # Sect. 4.3: stage 1 trains the heatmap branch; stage 2 freezes it and trains the regression branch.
        return [
            Stage("heatmap", heatmap_loss, lambda n: n.heatmap_branch(), lambda n: n.regression_branch(),
                  heatmap_argmax, profile.epochs),
            Stage("regression", regression_loss, lambda n: n.regression_branch(), lambda n: n.heatmap_branch(),
                  forward, profile.stage2_epochs),
        ]
    raise ValueError(f"unknown training objective {objective!r}")


# --- loop -----------------------------------------------------------------------------------

def batches(n: int, batch_size: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Shuffled index batches covering n samples once (the last one may be smaller)."""
    order = rng.permutation(n)
    return [order[start : start + batch_size] for start in range(0, n, batch_size)]


class AugmentedBatches(torch.utils.data.Dataset):
    """Batch i of an epoch, augmented; each sample's rng comes from (seed, epoch, index), so the
    result does not depend on the worker that makes it or on where a resumed run starts."""

    def __init__(self, split: "Split", augmenter: Augmenter | None, order: list[np.ndarray], seed: int, epoch: int) -> None:
        self.split, self.augmenter, self.order, self.seed, self.epoch = split, augmenter, order, seed, epoch

    def __len__(self) -> int:
        return len(self.order)

    def __getitem__(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        index = self.order[i]
        images, keypoints = self.split.images[index], self.split.keypoints[index]
        if self.augmenter is not None:
            pairs = [self.augmenter.apply(im, kp, np.random.default_rng([self.seed, self.epoch, int(j)]))
                     for im, kp, j in zip(images, keypoints, index)]
            images = np.stack([p[0] for p in pairs])
            keypoints = np.stack([p[1] for p in pairs]).astype(np.float32)
        return images, keypoints


def _worker_init(_: int) -> None:
    """Augmentation workers use one OpenCV thread: the training process owns the other cores."""
    import cv2

    cv2.setNumThreads(1)


def epoch_batches(split: "Split", augmenter: Augmenter | None, order: list[np.ndarray], seed: int, epoch: int,
                  workers: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The epoch's (images, keypoints) batches, augmented in `workers` background processes (0: here)."""
    data = AugmentedBatches(split, augmenter, order, seed, epoch)
    if workers <= 0 or augmenter is None:
        return (data[i] for i in range(len(data)))
    loader = torch.utils.data.DataLoader(data, batch_size=None, shuffle=False, num_workers=workers,
                                         worker_init_fn=_worker_init, prefetch_factor=4)
    return ((np.asarray(im), np.asarray(kp)) for im, kp in loader)


def as_batch(images: np.ndarray, channels_last: bool) -> torch.Tensor:
    """uint8 N×H×W×3 -> normalised float32 network input."""
    x = torch.from_numpy(to_input(images))
    return x.contiguous(memory_format=torch.channels_last) if channels_last else x


def predict_split(net: nn.Module, predict: Callable[[nn.Module, torch.Tensor], torch.Tensor], split: Split,
                  batch_size: int, channels_last: bool) -> np.ndarray:
    """Points of every image of a split, in eval mode and fp32 (as the detector runs)."""
    net.eval()
    out = []
    with torch.inference_mode():
        for start in range(0, len(split.images), batch_size):
            out.append(predict(net, as_batch(split.images[start : start + batch_size], channels_last)).float().numpy())
    return np.concatenate(out)


def validate(net: nn.Module, stage: Stage, split: Split, cfg: DictConfig) -> dict[str, float]:
    """Bins and error statistics of the network on the validation split."""
    pred = predict_split(net, stage.predict, split, max(16, cfg.profile.batch_size), cfg.channels_last)
    return point_metrics(pred, split.keypoints, split.mm_per_px)


def set_trainable(net: nn.Module, stage: Stage) -> list[nn.Parameter]:
    """Freeze the stage's frozen modules (eval mode, no grad); return the parameters it trains."""
    net.train()
    for module in stage.frozen(net):
        module.eval()
        for p in module.parameters():
            p.requires_grad_(False)
    params = []
    for module in stage.trainable(net):
        for p in module.parameters():
            p.requires_grad_(True)
            params.append(p)
    return params


def milestones(profile: TrainProfile, epochs: int) -> list[int]:
    """Epoch indices of the learning-rate drops for a stage of `epochs` epochs."""
    return sorted({max(1, round(f * epochs)) for f in profile.milestones if round(f * epochs) < epochs})


def budget_rate(profile: TrainProfile, fraction: float) -> float:
    """Learning rate after `fraction` of a time budget: lr × gamma per milestone passed."""
    return profile.lr * profile.gamma ** sum(fraction >= f for f in profile.milestones)


def train(cfg: DictConfig, command: str = "") -> Path:
    """Train the configured detector; returns the path of its best checkpoint."""
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    name = cfg.detector.name
    cls = get_plugin_class("detector", name)
    if not (isinstance(cls, type) and issubclass(cls, TorchPointDetector)):
        raise SystemExit(f"benchbench.train: detector {name!r} is not a trainable CNN detector")
    det_config = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(cls.Config), cfg.detector))
    out = Path(cfg.out) if cfg.out else trained_dir(name)
    out.mkdir(parents=True, exist_ok=True)
    profile: TrainProfile = OmegaConf.to_object(cfg.profile)

    torch.manual_seed(cfg.seed)
    net = cls.build_network(det_config)
    if cfg.channels_last:
        net = net.to(memory_format=torch.channels_last)
    # the resume file is read before the data, so that a refused one fails at once
    payload = read_resume(out, "benchbench.train") if cfg.resume else None
    train_split = load_split(cfg.dataset, cfg.train_split, profile.train_limit)
    val_split = load_split(cfg.dataset, cfg.val_split, profile.val_limit)
    data_fingerprint = hashlib.sha256(f"{train_split.fingerprint}:{val_split.fingerprint}".encode()).hexdigest()
    augment = Augmenter.from_config(cfg.augment) if cfg.augment.entries else None

    stages = stages_for(cls.objective, profile)
    loss_options = LossOptions(sigma=cfg.sigma, heatmap_weight=cfg.heatmap_weight)
    total_epochs = sum(s.epochs for s in stages)
    state = {"epoch": 0, "step": 0, "best": {}, "history": []}
    if payload is not None:
        check_same_run(payload, out, "benchbench.train", name, data_fingerprint)
        net.load_state_dict(payload["state_dict"])
        state = payload["train_state"]
        within = f", step {state['epoch_step']} of epoch {state['epoch'] + 1}" if state.get("epoch_step") else ""
        print(f"resuming from {out / RESUME_FILE} after epoch {state['epoch']}{within}", file=sys.stderr)
    elif cfg.init:
        try:
            start = load_into(net, Path(cfg.init).expanduser(), (3, CROP_SIZE, CROP_SIZE), grow=True)
        except (FileNotFoundError, ValueError) as exc:  # CheckpointMismatch is a ValueError
            raise SystemExit(f"benchbench.train: init={cfg.init}: {exc}") from exc
        print(f"starting from {cfg.init} ({start.epochs} epochs of {start.plugin})", file=sys.stderr)

    def meta_for(epoch: int, metrics: dict[str, float]) -> CheckpointMeta:
        return CheckpointMeta(
            plugin=name, network_class="", input_shape=(3, CROP_SIZE, CROP_SIZE), config=asdict(det_config),
            data_fingerprint=data_fingerprint, epochs=epoch, val_metrics=dict(metrics),
            train={"command": command, "config": OmegaConf.to_container(cfg, resolve=True),
                   "objective": cls.objective},
        )

    bf16 = training_bf16(cfg.bf16, "benchbench.train")
    first_epoch_of_stage = 0
    for stage_index, stage in enumerate(stages):
        stage_end = first_epoch_of_stage + stage.epochs
        if state["epoch"] >= stage_end:
            first_epoch_of_stage = stage_end
            continue
        if stage_index > 0 and state["epoch"] == first_epoch_of_stage:
            # The next stage starts from the previous stage's best weights, not its last ones.
            best_file = out / f"best_{stages[stage_index - 1].name}.pt"
            if best_file.is_file():
                net.load_state_dict(read_checkpoint(best_file)["state_dict"])
        params = set_trainable(net, stage)
        optimizer = torch.optim.Adam(params, lr=profile.lr)
        if payload is not None and payload.get("stage") == stage.name:
            optimizer.load_state_dict(payload["optimizer"])
        # The rate is a function of (profile, epoch) — of (profile, time spent) under a budget, set
        # before every step — so a resumed run follows the schedule it is given now.
        for group in optimizer.param_groups:
            group["lr"] = group["initial_lr"] = profile.lr
        budget = profile.max_minutes * 60 * stage.epochs / total_epochs
        spent = state.setdefault("spent", {})
        scheduler = None
        if not budget:
            scheduler = torch.optim.lr_scheduler.MultiStepLR(optimizer, milestones(profile, stage.epochs), profile.gamma)
            for _ in range(state["epoch"] - first_epoch_of_stage):
                scheduler.step()

        def save_resume() -> None:
            # mid-epoch: the weights after the epoch's last finished step, resumed from the next batch
            last = state["history"][-1]["val"] if state["history"] else {}
            save_epoch(out, net, meta_for(state["epoch"], last), [], train_state=state, stage=stage.name,
                       optimizer=optimizer.state_dict())

        saved_at = -float("inf")  # the first step of a run is saved at once: a run stopped early still resumes
        try:
            while state["epoch"] < stage_end:
                epoch = state["epoch"]
                if profile.max_steps and state["step"] >= profile.max_steps:
                    break
                started = time.perf_counter()
                set_trainable(net, stage)
                order = batches(len(train_split.images), profile.batch_size, np.random.default_rng([cfg.seed, epoch]))
                done = state.setdefault("epoch_step", 0)  # batches of this epoch trained before a stop
                losses = []
                progress = f", {spent.get(stage.name, 0) / 60:.1f}/{budget / 60:.1f} min" if budget else f"/{stage.epochs}"
                bar = tqdm(epoch_batches(train_split, augment, order[done:], cfg.seed, epoch, cfg.workers), total=len(order),
                           initial=done, desc=f"{name} {stage.name} epoch {epoch - first_epoch_of_stage + 1}{progress}",
                           unit="step", mininterval=1.0 if sys.stderr.isatty() else 30.0)
                last_val = state["history"][-1]["val"][SELECTION_METRIC] if state["history"] else float("nan")
                for images, keypoints in bar:
                    step_started = time.perf_counter()
                    if budget:
                        for group in optimizer.param_groups:
                            group["lr"] = budget_rate(profile, spent.get(stage.name, 0.0) / budget)
                    x = as_batch(images, cfg.channels_last)
                    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                        loss = stage.loss(net, x, torch.from_numpy(keypoints), loss_options)
                    optimizer.zero_grad(set_to_none=True)
                    loss.backward()
                    optimizer.step()
                    losses.append(float(loss.detach()))
                    state["step"] += 1
                    state["epoch_step"] += 1
                    bar.set_postfix(loss=f"{np.mean(losses[-50:]):.4g}", val_err=f"{last_val:.2f}px")
                    spent[stage.name] = spent.get(stage.name, 0.0) + time.perf_counter() - step_started
                    if time.monotonic() - saved_at >= cfg.checkpoint_s:
                        save_resume()
                        saved_at = time.monotonic()
                    if profile.max_steps and state["step"] >= profile.max_steps or budget and spent[stage.name] >= budget:
                        break
                bar.close()
                if scheduler is not None:
                    scheduler.step()
                metrics = validate(net, stage, val_split, cfg)
                # A spent budget ends the stage, whatever its epoch count.
                state["epoch"] = stage_end if budget and spent[stage.name] >= budget else epoch + 1
                state["epoch_step"] = 0
                entry = {"epoch": epoch + 1, "stage": stage.name, "loss": float(np.mean(losses)) if losses else float("nan"),
                         "seconds": time.perf_counter() - started, "lr": optimizer.param_groups[0]["lr"],
                         "val": metrics}
                state["history"].append(entry)
                best = state["best"].get(stage.name)
                improved = best is None or metrics[SELECTION_METRIC] < best[SELECTION_METRIC]
                if improved:
                    state["best"][stage.name] = metrics
                best_files = [f"best_{stage.name}.pt"] + (["best.pt"] if stage_index == len(stages) - 1 else [])
                save_epoch(out, net, meta_for(epoch + 1, metrics), best_files if improved else [], train_state=state,
                           stage=stage.name, optimizer=optimizer.state_dict())
                tqdm.write(
                    f"{name} {stage.name} epoch {epoch - first_epoch_of_stage + 1}: loss {entry['loss']:.4g}, "
                    f"val x-error {metrics[SELECTION_METRIC]:.2f} px, 0-1 px {metrics['bin_0_1.mean3']:.1%}, "
                    f"miss {metrics['bin_gt_20.mean3']:.1%}, {entry['seconds']:.0f} s"
                    + ("  (best)" if state["best"][stage.name] is metrics else ""),
                    file=sys.stderr,
                )
        except KeyboardInterrupt:
            save_resume()
            print(f"benchbench.train: stopped in epoch {state['epoch'] + 1} after step {state['step']}; "
                  f"{out / RESUME_FILE} written: run the same command again to resume", file=sys.stderr)
            raise SystemExit(130) from None  # the shell's status for a Ctrl-C
        first_epoch_of_stage = stage_end
        payload = None
    return out / "best.pt"


def train_detector(name: str, profile: str = "full", overrides: list[str] | None = None) -> Path:
    """Train detector `name` with a profile (and more overrides); returns its best checkpoint."""
    cfg = compose_config([f"detector={name}", f"profile={profile}", *(overrides or [])])
    return train(cfg, command=f"python -m benchbench.train detector={name} profile={profile}")


HELP = """\
usage: python -m benchbench.train detector=NAME [profile=quick|full] [KEY=VALUE ...] [--cfg]

Trains a CNN detector (lightpointnet, poseresnet, receptionnet, blazepose) on a dataset's
train split, validating on its val split every epoch; writes <out>/best.pt (best validation
x-error), best_<stage>.pt and last.pt (resume). Without out=, checkpoints go to
<cache>/train/<detector>/, where the detector finds them when detector.weights is empty.

Options (Hydra overrides):
  detector=NAME            the detector to train; its options as detector.KEY=VALUE
  dataset=NAME             synthetic_stills (default) or labelme (dataset.root=DIR)
  train_split=train val_split=val
  profile=quick|full|paper|budget
                           quick: a few hundred steps on a few images (tests); full: CPU-sized
                           (10 epochs, lr ×0.1 at 50% and 80%); paper: 100 epochs, ×0.1 at 30/60/90;
                           budget: 8 minutes of optimisation, lr ×0.1 at 50% and 80% of the time
  profile.max_minutes=X    stop after X minutes of optimisation (milestones then fall at fractions
                           of the time; BlazePose's stages share it by their epochs)
  profile.epochs=N profile.batch_size=N profile.lr=X profile.milestones=[0.3,0.6,0.9]
  augment.entries=[]       clean training (default: benchbench.data.augment's paper_entries: crops,
                           flips, rotation, perspective, then `mixed` corruptions for half the images)
  heatmap_weight=1.0       integral models: weight of the KL(Gaussian ‖ softmax heatmap) regulariser
                           added to the L1 loss (0: plain integral loss); sigma= sets its width
  init=PATH                start from a checkpoint's weights, fresh optimiser and schedule (e.g.
                           plugins/detectors/weights/lightpointnet.pt, to train the shipped model on)
  seed=0 resume=true out=DIR bf16=true channels_last=true threads=N workers=1 sigma=2.0
  --cfg                    print the resolved config and exit

Examples:
  python -m benchbench.train detector=lightpointnet
  python -m benchbench.train roi=yolov3_tiny epochs=12      (RoI calibration: benchbench.train.roi --help)
  python -m benchbench.train refiner=patch max_minutes=40    (point refinement: refiner=patch --help)
  python -m benchbench.train detector=poseresnet profile=quick out=/tmp/prn
  python -m benchbench.train detector=lightpointnet dataset=labelme dataset.root=/data/wheel
"""


def main(argv: list[str] | None = None) -> int:
    """Parse Hydra-style overrides, train, and print where the best checkpoint is."""
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a.startswith("roi=") for a in args):
        # RoI locators train in their own loop (boxes on full frames, not points on crops).
        from benchbench.train.roi import main as train_roi_main

        return train_roi_main(args)
    if any(a.startswith("refiner=") for a in args):
        # Refiners train on patches around given points, in their own loop.
        from benchbench.train.refiner import main as train_refiner_main

        return train_refiner_main(args)
    if "-h" in args or "--help" in args:
        print(HELP)
        return 0
    show = "--cfg" in args
    args = [a for a in args if a != "--cfg"]
    cfg = compose_config(args)
    if show:
        print(OmegaConf.to_yaml(cfg))
        return 0
    best = train(cfg, command="python -m benchbench.train " + " ".join(shlex.quote(a) for a in args))
    print(best)
    return 0

