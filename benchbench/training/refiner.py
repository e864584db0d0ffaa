"""Training the patch refiner (benchbench.nn.refiner).

The refiner learns to move a point that lies within a few pixels of its place onto it: every
step takes a batch of training crops, puts each point's patch centre at the truth moved by up to
±`jitter_px` in x and y, and penalises the L1 distance of the refined point to the truth. A
share of the batches (`corrupt_fraction`) comes from a copy of the crops corrupted once by the
`corruption` plugin. Beside it a motion term rewards following the wheel: pairs of crops of one
swing set (one scene, the wheel at two positions) are refined, and the error of the difference
of their D = x_w − x_r1 is penalised, so that a network cannot lower its loss by placing P_w at
a typical distance from the rail. The best epoch on the validation split (mean x-error) is kept as best.pt.
With `init`, training starts from a refiner checkpoint of the same network options (a fine-tune).
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np
import torch
from tqdm import tqdm

from benchbench.core.config import build_plugin
from benchbench.metrics.bins import point_metrics
from benchbench.nn.checkpoints import (CheckpointMeta, CheckpointMismatch, checkpoint_meta, export_weights, load_into,
                                       read_checkpoint)
from benchbench.nn.refiner import PatchRefinerNet, trained_refiner_dir
from benchbench.training.cascade import cascade_centres, detector_points
from benchbench.training.epochs import read_resume
from benchbench.training.loop import MEAN_X_ERROR, Run, Stage, train_loop
from benchbench.training.options import RunOptions
from benchbench.training.overrides import parse_overrides
from benchbench.training.schedule import DecaySchedule, StepDecay
from benchbench.training.splits import Split, joint_fingerprint, load_split
from benchbench.training.swing import MotionTermOptions, SwingSets, d_change_error, load_swing, pair_index

PROGRAM = "benchbench.train refiner"


@dataclass
class RefinerTrainConfig(MotionTermOptions, RunOptions):
    """Trains the patch refiner on a dataset's crops from centres near the truth, with a motion term on
    swing-set pairs; keeps the best epoch (validation x-error) as <run_dir>/best.pt. Resumes from
    <run_dir>/last.pt when the options are the same."""

    refiner: str = "patch"
    """The refiner plugin whose network is trained."""
    dataset: dict[str, Any] = field(default_factory=lambda: {"name": "synthetic_stills"})
    """Dataset plugin config without the split (RoI crops with keypoints)."""
    patch: int = 48
    """Side of the full-resolution patch around each point, in pixels (a multiple of 8)."""
    width: int = 32
    """Channels of the trunk's middle stage (the stem has half, the last stage twice as many)."""
    hidden: int = 128
    """Units of the head's hidden layer."""
    context: int = 0
    """Side in pixels of a second, wider patch sampled at the patch's size beside it (0: none; a multiple of `patch`)."""
    jitter_px: float = 5.0
    """Patch centres lie at the truth moved by up to this many pixels in x and in y."""
    cascade: list[str] = field(default_factory=list)
    """Detectors whose own points on the training crops are patch centres too (empty: only jittered truths)."""
    cascade_fraction: float = 0.5
    """Share of the points whose centre is a cascade detector's point (one of them, drawn per point)."""
    cascade_jitter_px: float = 1.0
    """A cascade detector's point is moved by up to this many pixels in x and y."""
    y_weight: float = 1.0
    """Weight of the y error beside the x error in the point loss (x is what the bins score and D uses)."""
    corruption: dict[str, Any] = field(default_factory=lambda: {"name": "mixed"})
    """Corruption plugin config of the corrupted copy of the training crops."""
    corrupt_fraction: float = 0.5
    """Share of the batches drawn from the corrupted copy of the training crops."""
    swing_shifts: int = 2
    """Wheel positions per scene of the training swing sets the motion term pairs (0: none); on by default
    for a refiner, its error in px."""
    batch: int = 32
    lr: float = 1e-3
    milestones: list[float] = field(default_factory=lambda: [0.6, 0.85])
    """Learning-rate drops ×`gamma` at these fractions of the time budget (or of the epochs without one)."""
    gamma: float = 0.1
    epochs: int = 40
    max_minutes: float = 0.0
    """Wall-clock budget of optimisation (0: none); training stops when it is spent."""
    max_steps: int = 0
    """Stop after this many steps in all (0: no limit)."""
    train_limit: int = 0
    """Train on the first N training crops (0: all)."""
    val_limit: int = 384
    """Validate on the first N validation crops (0: all)."""
    run_dir: str = ""
    """Checkpoints; empty: <cache>/train/refiner_<refiner>, where the refiner looks for weights."""
    export: str = ""
    """Also copy the best epoch's weights here (e.g. the shipped file); empty: only <run_dir>/best.pt."""
    init: str = ""
    """Start from this refiner checkpoint (same patch, width, hidden and context) instead of random weights;
    a run that resumes from last.pt ignores it."""


def network_options(config: RefinerTrainConfig) -> dict[str, int]:
    """The PatchRefinerNet arguments of a training config (also the checkpoint's config)."""
    return {"patch": config.patch, "width": config.width, "hidden": config.hidden, "context": config.context}


def corrupted_copy(split: Split, corruption: dict[str, Any], seed: int) -> np.ndarray:
    """Every crop of a split corrupted once, each with an rng of its own (photometric corruptions only)."""
    plugin = build_plugin("corruption", corruption)
    out = np.empty_like(split.images)
    for i, image in enumerate(tqdm(split.images, desc="corrupting", unit="img", leave=False)):
        corrupted, keypoints = plugin(image, plugin.config.severity, np.random.default_rng([seed, i]), split.keypoints[i])
        if keypoints is not None and not np.allclose(keypoints, split.keypoints[i]):
            raise ValueError(f"corruption {plugin.config.name!r} moves the points; the refiner trains on photometric ones")
        out[i] = corrupted
    return out


def jittered(keypoints: np.ndarray, jitter: float, rng: np.random.Generator) -> np.ndarray:
    """The points moved by a uniform offset of up to ±jitter px in x and y each."""
    return (keypoints + rng.uniform(-jitter, jitter, keypoints.shape)).astype(np.float32)


def refine(net: PatchRefinerNet, images: np.ndarray, centres: np.ndarray) -> torch.Tensor:
    """The network's refined points for uint8 crops and patch centres."""
    return net(torch.from_numpy(np.ascontiguousarray(images, dtype=np.uint8)), torch.from_numpy(centres))


def motion_loss(net: PatchRefinerNet, swing: SwingSets, pairs: int, jitter: float, rng: np.random.Generator) -> torch.Tensor:
    """L1 (px) of the error of D's change between two crops of one swing set, refined from jittered truths, over `pairs` pairs."""
    index = pair_index(swing, pairs, rng)
    points = refine(net, swing.images[index], jittered(swing.keypoints[index], jitter, rng))
    return d_change_error(points, torch.from_numpy(swing.keypoints[index]))


def point_loss(points: torch.Tensor, truth: np.ndarray, y_weight: float) -> torch.Tensor:
    """Mean of |x error| + y_weight·|y error| over the points (px)."""
    error = (points - torch.from_numpy(truth)).abs()
    return (error[..., 0] + y_weight * error[..., 1]).mean()


def validate(net: PatchRefinerNet, split: Split, centres: np.ndarray, batch: int) -> dict[str, float]:
    """Bins and errors on the validation crops refined from the given centres (the same every epoch)."""
    net.eval()
    with torch.inference_mode():
        out = [refine(net, split.images[s : s + batch], centres[s : s + batch]).numpy() for s in range(0, len(centres), batch)]
    return point_metrics(np.concatenate(out), split.keypoints, split.mm_per_px)


def options(config: RefinerTrainConfig) -> dict[str, Any]:
    """The options a resumed run must share with the one it continues."""
    keep = ("patch", "width", "hidden", "context", "jitter_px", "cascade", "cascade_fraction", "cascade_jitter_px",
            "y_weight", "corruption", "corrupt_fraction", "swing_shifts", "batch", "seed")
    return {k: v for k, v in asdict(config).items() if k in keep}


def summary(metrics: dict[str, float]) -> str:
    """An epoch's validation figures: mean x-error and each point's share within 0-1 px."""
    return (f"val x-error {metrics[MEAN_X_ERROR.metric]:.2f} px, 0-1 px P_w {metrics['bin_0_1.P_w']:.1%} "
            f"P_r1 {metrics['bin_0_1.P_r1']:.1%} P_r2 {metrics['bin_0_1.P_r2']:.1%}")


def start_from(net: PatchRefinerNet, config: RefinerTrainConfig) -> None:
    """Load the weights of refiner checkpoint `config.init` into `net`, or stop naming the file and what is wrong."""
    path = Path(config.init).expanduser()
    try:
        # the options first: a network of other sizes would otherwise be refused tensor by tensor
        trained = checkpoint_meta(read_checkpoint(path)).config
        if trained != network_options(config):
            raise CheckpointMismatch(f"its network options {trained} are not this run's {network_options(config)}")
        start = load_into(net, path, (3, config.patch, config.patch))
    except (FileNotFoundError, ValueError, KeyError, TypeError) as exc:  # CheckpointMismatch is a ValueError
        raise SystemExit(f"{PROGRAM}: init={config.init}: {exc}") from exc
    print(f"starting from {config.init} ({start.epochs} epochs of {start.plugin})", file=sys.stderr)


def train(config: RefinerTrainConfig, command: str = "") -> Path:
    """Train the refiner; returns the path of its best checkpoint."""
    if config.threads:
        torch.set_num_threads(config.threads)
    # built first: a network option it refuses (a context that is no multiple of the patch) stops before any data loads
    torch.manual_seed(config.seed)
    net = PatchRefinerNet(**network_options(config))
    run_dir = Path(config.run_dir) if config.run_dir else trained_refiner_dir(config.refiner)
    run_dir.mkdir(parents=True, exist_ok=True)
    payload = read_resume(run_dir, PROGRAM) if config.resume else None
    if payload is None and config.init:
        start_from(net, config)
    train_split = load_split(config.dataset, config.train_split, config.train_limit)
    val_split = load_split(config.dataset, config.val_split, config.val_limit)
    swing = load_swing(config.dataset, config.train_split, config.swing_shifts) if config.swing_shifts else None
    fingerprint = joint_fingerprint(train_split.fingerprint, val_split.fingerprint, swing.fingerprint if swing else "")
    detected = [detector_points(name, train_split) for name in config.cascade]
    if config.cascade:
        # validation starts where the refiner will: at the detector's points, however far off (a miss at the truth)
        first = detector_points(config.cascade[0], val_split)
        val_centres = np.where(np.isfinite(first), first, val_split.keypoints).astype(np.float32)
    else:
        val_centres = jittered(val_split.keypoints, config.jitter_px, np.random.default_rng([config.seed, 1]))
    corrupted = corrupted_copy(train_split, config.corruption, config.seed) if config.corrupt_fraction > 0 else None

    def centres(index: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        truth = train_split.keypoints[index]
        out = jittered(truth, config.jitter_px, rng)
        if detected:
            pick = rng.integers(0, len(detected), truth.shape[:2])
            stacked = np.stack([points[index] for points in detected])
            chosen = np.take_along_axis(stacked, pick[None, :, :, None], axis=0)[0]
            near = cascade_centres(truth, chosen, config.jitter_px, config.cascade_jitter_px, rng)
            use = rng.random(truth.shape[:2]) < config.cascade_fraction
            out = np.where(use[..., None], near, out)
        return out

    def batches(epoch: int, order: list[np.ndarray], first: int) -> Iterator[tuple[np.ndarray, np.random.Generator]]:
        for number, index in enumerate(order, start=first):
            yield index, np.random.default_rng([config.seed, epoch, number])

    def loss(batch: tuple[np.ndarray, np.random.Generator]) -> torch.Tensor:
        index, rng = batch
        source = corrupted if corrupted is not None and rng.random() < config.corrupt_fraction else train_split.images
        points = refine(net, source[index], centres(index, rng))
        value = point_loss(points, train_split.keypoints[index], config.y_weight)
        if swing is not None:
            value = value + config.swing_weight * motion_loss(net, swing, config.swing_pairs, config.jitter_px, rng)
        return value

    def validation() -> dict[str, float]:
        return validate(net, val_split, val_centres, 2 * config.batch)

    def fit() -> list[torch.nn.Parameter]:
        net.train()
        return list(net.parameters())

    decay = StepDecay(config.lr, config.gamma, tuple(config.milestones))
    run = Run(
        program=PROGRAM, label=config.refiner, out=run_dir, network=net, plugin=config.refiner,
        data_fingerprint=fingerprint, samples=len(train_split.images), batch_size=config.batch, batches=batches,
        optimizer=lambda params: torch.optim.Adam(params, lr=config.lr),
        schedule=lambda optimizer, stage, state: DecaySchedule(decay, budgeted=bool(stage.budget_s)),
        meta=lambda epoch, metrics: CheckpointMeta(
            plugin=config.refiner, axis="refiner", network_class="", input_shape=(3, config.patch, config.patch),
            config=network_options(config), data_fingerprint=fingerprint, epochs=epoch, val_metrics=dict(metrics),
            train={"command": command, "config": asdict(config), "options": options(config)}),
        selection=MEAN_X_ERROR, summary=summary, seed=config.seed, options=options(config), max_steps=config.max_steps,
        checkpoint_s=config.checkpoint_s,
    )
    train_loop(run, [Stage("refiner", config.epochs, loss, validation, fit, budget_s=config.max_minutes * 60)], payload)
    if config.export:
        export_weights(run_dir / "best.pt", config.export, half=False)
    return run_dir / "best.pt"


def refiner_config(args: Sequence[str]) -> RefinerTrainConfig:
    """The refiner training config of command-line overrides (KEY=VALUE ...)."""
    return parse_overrides(RefinerTrainConfig, args)
