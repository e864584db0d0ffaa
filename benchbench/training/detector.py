"""Training a CNN detector: Adam with drops at milestones, shuffled augmented batches, validation every
epoch keeping the best checkpoint by validation error (never test), resume, seeds.

The objective comes from the detector class (benchbench.training.objectives): integral L1 loss on
normalised coordinates, heatmap cross-entropy against Gaussian targets, or BlazePose's two stages.
"""

from __future__ import annotations

import itertools
import shlex
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Iterator, Sequence

import numpy as np
import torch

from benchbench.core.keypoints import CROP_SIZE
from benchbench.core.registry import get_plugin_class
from benchbench.data.augment import AugmentConfig, Augmenter, PaperAugmentation
from benchbench.metrics.bins import point_metrics
from benchbench.nn.checkpoints import CheckpointMeta, load_into
from benchbench.nn.cpu import training_bf16
from benchbench.nn.batched import predict_batched
from benchbench.nn.detector import TorchPointDetector, to_input, trained_dir
from benchbench.training.batches import as_batch, epoch_batches
from benchbench.training.epochs import read_resume
from benchbench.training.loop import MEAN_X_ERROR, Run, Stage, train_loop
from benchbench.training.objectives import LossOptions, ObjectiveStage, objective_of, set_trainable
from benchbench.training.options import RunOptions
from benchbench.training.overrides import Group, parse_overrides, plugin_group
from benchbench.training.profiles import PROFILES, TrainProfile
from benchbench.training.schedule import DecaySchedule, StepDecay
from benchbench.training.splits import joint_fingerprint, load_split
from benchbench.training.swing import MotionTermOptions, d_change_error, load_swing, pair_crops, pair_index

PROGRAM = "benchbench.train"

def trainable(name: str) -> bool:
    """Whether detector `name` is a CNN the trainer can train."""
    cls = get_plugin_class("detector", name)
    return isinstance(cls, type) and issubclass(cls, TorchPointDetector)


def profile_node(name: str) -> TrainProfile:
    """A copy of the profile `name`."""
    return TrainProfile(**asdict(PROFILES[name]))


@dataclass
class DetectorTrainConfig(MotionTermOptions, RunOptions):
    """Trains a CNN detector on a dataset's train split, validating on its val split every epoch; writes
    <out>/best.pt (best validation x-error), best_<stage>.pt and last.pt (resume).

    The motion term (`swing_shifts=N`) needs an integral objective; its error of D's change is
    normalised like the point loss."""

    GROUPS: ClassVar[dict[str, Group]] = {
        "detector": plugin_group("detector", "lightpointnet", trainable),
        "dataset": plugin_group("dataset", "synthetic_stills"),
        "profile": Group("full", profile_node, lambda: list(PROFILES)),
    }
    detector: Any = None
    """The detector to train; its options as detector.KEY=VALUE."""
    dataset: Any = None
    """The dataset of 256×256 crops with points (dataset=labelme dataset.root=DIR for labelled images)."""
    profile: TrainProfile = field(default_factory=TrainProfile)
    """How long and how hard to train (the presets below); each key as profile.KEY=VALUE."""
    augment: AugmentConfig = field(default_factory=PaperAugmentation)
    """Training augmentation from the corruption plugins (augment.entries=[]: clean training)."""
    out: str = ""
    """Checkpoint folder; empty: <cache>/train/<detector> (where the detector looks for weights)."""
    init: str = ""
    """Start from this checkpoint's weights (the shipped ones, say) with a fresh optimiser and
    schedule; a network of another class or input shape is refused, except the class a network
    grows from (a LightPointNet checkpoint for lightpointnet_skip). Ignored when resuming."""
    bf16: bool = True
    """bfloat16 autocast for forward and backward where the CPU has bf16 kernels (AVX-512 BF16 / AMX): faster
    there; elsewhere training runs in fp32 and says so."""
    channels_last: bool = True
    """NHWC memory layout of the batches (faster convolutions on CPU)."""
    workers: int = 1
    """Background processes preparing augmented batches (0: augment in the training process)."""
    sigma: float = 2.0
    """Gaussian heatmap target width in heatmap cells (heatmap objectives and the regulariser)."""
    heatmap_weight: float = 1.0
    """Integral objectives: weight of the KL term pulling each softmax heatmap towards a Gaussian
    at the true point (0: the plain integral L1 loss)."""
    swing_augment: bool = True
    """Augment each swing crop of the motion term as the training batches are (`augment`), its truth moved with it."""


def detector_config(args: Sequence[str]) -> DetectorTrainConfig:
    """The training config of command-line overrides (detector=NAME profile=NAME KEY=VALUE ...)."""
    return parse_overrides(DetectorTrainConfig, args, DetectorTrainConfig.GROUPS)


def summary(metrics: dict[str, float]) -> str:
    """An epoch's validation figures: mean x-error, share within 0-1 px, misses."""
    return (f"val x-error {metrics[MEAN_X_ERROR.metric]:.2f} px, 0-1 px {metrics['bin_0_1.mean3']:.1%}, "
            f"miss {metrics['bin_gt_20.mean3']:.1%}")


def train(config: DetectorTrainConfig, command: str = "") -> Path:
    """Train the configured detector; returns the path of its best checkpoint."""
    if config.threads:
        torch.set_num_threads(config.threads)
    name = config.detector.name
    cls = get_plugin_class("detector", name)
    if not trainable(name):
        raise SystemExit(f"{PROGRAM}: detector {name!r} is not a trainable CNN detector")
    out = Path(config.out) if config.out else trained_dir(name)
    out.mkdir(parents=True, exist_ok=True)
    profile = config.profile

    torch.manual_seed(config.seed)
    net = cls.build_network(config.detector)
    if config.channels_last:
        net = net.to(memory_format=torch.channels_last)
    objective = objective_of(name, cls.objective, LossOptions(sigma=config.sigma, heatmap_weight=config.heatmap_weight))
    objective.check(net, name)
    if config.swing_shifts and not objective.points_have_gradient:
        raise SystemExit(f"{PROGRAM}: swing_shifts={config.swing_shifts}: the motion term needs the differentiable "
                         f"points of an integral objective; detector {name!r} trains by {cls.objective!r}")
    # the resume file is read before the data, so that a refused one fails at once
    payload = read_resume(out, PROGRAM) if config.resume else None
    dataset = asdict(config.dataset)
    train_split = load_split(dataset, config.train_split, profile.train_limit)
    val_split = load_split(dataset, config.val_split, profile.val_limit)
    swing = load_swing(dataset, config.train_split, config.swing_shifts) if config.swing_shifts else None
    augment = Augmenter.from_config(config.augment) if config.augment.entries else None
    if payload is None and config.init:
        try:
            start = load_into(net, Path(config.init).expanduser(), (3, CROP_SIZE, CROP_SIZE), grow=True)
        except (FileNotFoundError, ValueError) as exc:  # CheckpointMismatch is a ValueError
            raise SystemExit(f"{PROGRAM}: init={config.init}: {exc}") from exc
        print(f"starting from {config.init} ({start.epochs} epochs of {start.plugin})", file=sys.stderr)

    bf16 = training_bf16(config.bf16, PROGRAM)
    memory_format = torch.channels_last if config.channels_last else torch.contiguous_format
    objective_stages = objective.stages(profile)
    total_epochs = sum(s.epochs for s in objective_stages)

    def stage_of(index: int, stage: ObjectiveStage) -> Stage:
        def loss(batch: tuple[tuple[np.ndarray, np.ndarray], np.random.Generator]) -> torch.Tensor:
            (images, keypoints), rng = batch
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                value = stage.loss(net, as_batch(images, config.channels_last), torch.from_numpy(keypoints))
                if swing is not None:
                    images, truth = pair_crops(swing, pair_index(swing, config.swing_pairs, rng),
                                               augment if config.swing_augment else None, rng)
                    points = net(as_batch(images, config.channels_last)).float()
                    value = value + config.swing_weight * d_change_error(points, torch.from_numpy(truth)) / CROP_SIZE
                return value

        def validate() -> dict[str, float]:
            # in eval mode and fp32, as the detector runs
            net.eval()
            pred = predict_batched(lambda x: stage.predict(net, x), val_split.images, max(16, profile.batch_size),
                                   prepare=to_input, memory_format=memory_format)
            return point_metrics(pred, val_split.keypoints, val_split.mm_per_px)

        last = index == len(objective_stages) - 1
        return Stage(stage.name, stage.epochs, loss, validate, lambda: set_trainable(net, stage),
                     best_files=(f"best_{stage.name}.pt", *(["best.pt"] if last else [])),
                     budget_s=profile.max_minutes * 60 * stage.epochs / total_epochs if total_epochs else 0.0)

    data_fingerprint = joint_fingerprint(train_split.fingerprint, val_split.fingerprint, *([swing.fingerprint] if swing else []))

    def batches(epoch: int, order: list[np.ndarray], first: int) -> Iterator[tuple[tuple[np.ndarray, np.ndarray], np.random.Generator]]:
        # each step's motion pairs come from (seed, epoch, step), so a resumed run draws the same ones
        rngs = (np.random.default_rng([config.seed, epoch, number]) for number in itertools.count(first))
        return zip(epoch_batches(train_split, augment, order, config.seed, epoch, config.workers), rngs)
    decay = StepDecay(profile.lr, profile.gamma, tuple(profile.milestones))
    run = Run(
        program=PROGRAM, label=name, out=out, network=net, plugin=name, data_fingerprint=data_fingerprint,
        samples=len(train_split.images), batch_size=profile.batch_size,
        batches=batches,
        optimizer=lambda params: torch.optim.Adam(params, lr=profile.lr),
        schedule=lambda optimizer, stage, state: DecaySchedule(decay, budgeted=bool(stage.budget_s)),
        meta=lambda epoch, metrics: CheckpointMeta(
            plugin=name, network_class="", input_shape=(3, CROP_SIZE, CROP_SIZE), config=asdict(config.detector),
            data_fingerprint=data_fingerprint, epochs=epoch, val_metrics=dict(metrics),
            train={"command": command, "config": asdict(config), "objective": cls.objective}),
        selection=MEAN_X_ERROR, summary=summary, seed=config.seed, max_steps=profile.max_steps,
        checkpoint_s=config.checkpoint_s,
    )
    train_loop(run, [stage_of(i, s) for i, s in enumerate(objective_stages)], payload)
    return out / "best.pt"


def train_detector(name: str, profile: str = "full", overrides: Sequence[str] = ()) -> Path:
    """Train detector `name` with a profile (and more overrides); returns its best checkpoint."""
    args = [f"detector={name}", f"profile={profile}", *overrides]
    return train(detector_config(args), command="python -m benchbench.train " + " ".join(map(shlex.quote, args)))
