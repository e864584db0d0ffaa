"""python -m benchbench.train refiner=patch [KEY=VALUE ...]: train the patch refiner (benchbench.nn.refiner).

The refiner learns to move a point that lies within a few pixels of its place onto it: every
step takes a batch of training crops, puts each point's patch centre at the truth moved by up to
±`jitter_px` in x and y, and penalises the L1 distance of the refined point to the truth. A
share of the batches (`corrupt_fraction`) comes from a copy of the crops corrupted once by the
`corruption` plugin. Beside it a motion term rewards following the wheel: pairs of crops of one
swing set (one scene, the wheel at two positions) are refined, and the error of the difference
of their D = x_w − x_r1 is penalised, so that a network cannot lower its loss by placing P_w at
a typical distance from the rail. A checkpoint after every epoch (resumed when the same run is
started again), the best epoch on the validation split (mean x-error) kept as best.pt.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import OmegaConf
from tqdm import tqdm

from benchbench.core.config import build_plugin
from benchbench.metrics.bins import point_metrics
from benchbench.nn.checkpoints import CheckpointMeta, export_weights
from benchbench.nn.detector import to_input
from benchbench.nn.refiner import PatchRefinerNet, trained_refiner_dir
from benchbench.train.epochs import RESUME_FILE, check_same_options, check_same_run, read_resume, save_epoch
from benchbench.train.trainer import SELECTION_METRIC, Split, TrainProfile, budget_rate, load_split

PROGRAM = "benchbench.train refiner"


@dataclass
class TrainRefinerConfig:
    """Everything a refiner training run depends on."""

    refiner: str = "patch"
    dataset: dict[str, Any] = field(default_factory=lambda: {"name": "synthetic_stills"})
    """Dataset plugin config without the split (RoI crops with keypoints)."""
    train_split: str = "train"
    val_split: str = "val"
    patch: int = 48
    """Side of the full-resolution patch around each point, in pixels (a multiple of 8)."""
    width: int = 32
    """Channels of the trunk's middle stage (the stem has half, the last stage twice as many)."""
    hidden: int = 128
    jitter_px: float = 5.0
    """Patch centres lie at the truth moved by up to this many pixels in x and in y."""
    corruption: dict[str, Any] = field(default_factory=lambda: {"name": "mixed"})
    corrupt_fraction: float = 0.5
    """Share of the batches drawn from the corrupted copy of the training crops."""
    swing_shifts: int = 2
    """Wheel positions per scene of the training swing sets the motion term pairs (0: no motion term)."""
    swing_pairs: int = 8
    """Pairs of swing crops per step."""
    swing_weight: float = 1.0
    """Weight of the motion term (L1 of the error of D's difference within a pair, px) beside the point loss."""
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
    val_limit: int = 384
    """Validate on the first N validation crops (0: all)."""
    seed: int = 0
    threads: int = 0
    """torch threads (0: torch's default)."""
    run_dir: str = ""
    """Checkpoints; empty: <cache>/train/refiner_<refiner>, where the refiner looks for weights."""
    export: str = ""
    """Also copy the best epoch's weights here (e.g. the shipped file); empty: only <run_dir>/best.pt."""
    resume: bool = True
    """Continue from <run_dir>/last.pt where it exists (made with the same options and data)."""


def network_options(config: TrainRefinerConfig) -> dict[str, int]:
    """The PatchRefinerNet arguments of a training config (also the checkpoint's config)."""
    return {"patch": config.patch, "width": config.width, "hidden": config.hidden}


@dataclass
class SwingSets:
    """Crops of swing sets in memory, with the index of the set each belongs to."""

    images: np.ndarray
    keypoints: np.ndarray
    sets: np.ndarray
    fingerprint: str


def load_swing(dataset: dict[str, Any], split: str, shifts: int) -> SwingSets:
    """The swing sets of a split (every scene at `shifts` wheel positions) as arrays."""
    data = build_plugin("dataset", {**dataset, "split": split, "swing_shifts": shifts})
    images, points, groups = [], [], []
    for sample in tqdm(data, total=len(data), desc=f"loading swing sets of {split}", unit="img", leave=False):
        images.append(sample.image)
        points.append(sample.keypoints)
        groups.append(sample.meta.group)
    _, sets = np.unique(np.asarray(groups), return_inverse=True)
    return SwingSets(np.stack(images), np.stack(points).astype(np.float32), sets, data.fingerprint())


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
    return net(torch.from_numpy(to_input(images)), torch.from_numpy(centres))


def motion_loss(net: PatchRefinerNet, swing: SwingSets, pairs: int, jitter: float, rng: np.random.Generator) -> torch.Tensor:
    """L1 (px) of the error of D's difference between two crops of one swing set, over `pairs` random pairs."""
    first = rng.integers(0, len(swing.sets), pairs)
    second = np.array([rng.choice(np.flatnonzero((swing.sets == swing.sets[i]) & (np.arange(len(swing.sets)) != i)))
                       for i in first])
    index = np.concatenate([first, second])
    truth = torch.from_numpy(swing.keypoints[index])
    points = refine(net, swing.images[index], jittered(swing.keypoints[index], jitter, rng))
    d, d_true = points[:, 0, 0] - points[:, 1, 0], truth[:, 0, 0] - truth[:, 1, 0]
    return ((d[:pairs] - d[pairs:]) - (d_true[:pairs] - d_true[pairs:])).abs().mean()


def validate(net: PatchRefinerNet, split: Split, jitter: float, seed: int, batch: int) -> dict[str, float]:
    """Bins and errors on the validation crops refined from centres jittered as in training (the same every epoch)."""
    centres = jittered(split.keypoints, jitter, np.random.default_rng([seed, 1]))
    net.eval()
    with torch.inference_mode():
        out = [refine(net, split.images[s : s + batch], centres[s : s + batch]).numpy() for s in range(0, len(centres), batch)]
    return point_metrics(np.concatenate(out), split.keypoints, split.mm_per_px)


def options(config: TrainRefinerConfig) -> dict[str, Any]:
    """The options a resumed run must share with the one it continues."""
    keep = ("patch", "width", "hidden", "jitter_px", "corruption", "corrupt_fraction", "swing_shifts", "batch", "seed")
    return {k: v for k, v in asdict(config).items() if k in keep}


def train(config: TrainRefinerConfig, command: str = "") -> Path:
    """Train the refiner; returns the path of its best checkpoint."""
    if config.threads:
        torch.set_num_threads(config.threads)
    run_dir = Path(config.run_dir) if config.run_dir else trained_refiner_dir(config.refiner)
    run_dir.mkdir(parents=True, exist_ok=True)
    payload = read_resume(run_dir, PROGRAM) if config.resume else None
    dataset = OmegaConf.create(config.dataset)
    train_split = load_split(dataset, config.train_split, config.train_limit)
    val_split = load_split(dataset, config.val_split, config.val_limit)
    swing = load_swing(config.dataset, config.train_split, config.swing_shifts) if config.swing_shifts else None
    fingerprint = hashlib.sha256(
        f"{train_split.fingerprint}:{val_split.fingerprint}:{swing.fingerprint if swing else ''}".encode()).hexdigest()

    torch.manual_seed(config.seed)
    net = PatchRefinerNet(**network_options(config))
    optimizer = torch.optim.Adam(net.parameters(), lr=config.lr)
    state: dict[str, Any] = {"epoch": 0, "step": 0, "spent": 0.0, "best": None, "history": []}
    if payload is not None:
        check_same_run(payload, run_dir, PROGRAM, config.refiner, fingerprint)
        check_same_options(payload, run_dir, PROGRAM, options(config))
        net.load_state_dict(payload["state_dict"])
        optimizer.load_state_dict(payload["optimizer"])
        state = payload["train_state"]
        print(f"resuming from {run_dir / RESUME_FILE} after epoch {state['epoch']}", file=sys.stderr)
    corrupted = corrupted_copy(train_split, config.corruption, config.seed) if config.corrupt_fraction > 0 else None
    schedule = TrainProfile(lr=config.lr, gamma=config.gamma, milestones=list(config.milestones))
    budget = config.max_minutes * 60

    def meta_for(epoch: int, metrics: dict[str, float]) -> CheckpointMeta:
        return CheckpointMeta(
            plugin=config.refiner, axis="refiner", network_class="", input_shape=(3, config.patch, config.patch),
            config=network_options(config), data_fingerprint=fingerprint, epochs=epoch, val_metrics=dict(metrics),
            train={"command": command, "config": asdict(config), "options": options(config)},
        )

    def spent_fraction() -> float:
        return state["spent"] / budget if budget else state["epoch"] / config.epochs

    def finished() -> bool:
        return (state["epoch"] >= config.epochs or bool(budget) and state["spent"] >= budget
                or bool(config.max_steps) and state["step"] >= config.max_steps)

    while not finished():
        epoch = state["epoch"]
        rng = np.random.default_rng([config.seed, epoch])
        order = rng.permutation(len(train_split.images))
        net.train()
        losses = []
        bar = tqdm(range(0, len(order), config.batch), desc=f"refiner epoch {epoch + 1}", unit="step",
                   mininterval=1.0 if sys.stderr.isatty() else 30.0)
        for start in bar:
            started = time.perf_counter()
            for group in optimizer.param_groups:
                group["lr"] = budget_rate(schedule, spent_fraction())
            index = order[start : start + config.batch]
            source = corrupted if corrupted is not None and rng.random() < config.corrupt_fraction else train_split.images
            truth = train_split.keypoints[index]
            points = refine(net, source[index], jittered(truth, config.jitter_px, rng))
            loss = (points - torch.from_numpy(truth)).abs().mean()
            if swing is not None:
                loss = loss + config.swing_weight * motion_loss(net, swing, config.swing_pairs, config.jitter_px, rng)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            losses.append(float(loss.detach()))
            state["step"] += 1
            state["spent"] += time.perf_counter() - started
            bar.set_postfix(loss=f"{np.mean(losses[-50:]):.3f}")
            if finished():
                break
        bar.close()
        metrics = validate(net, val_split, config.jitter_px, config.seed, 2 * config.batch)
        state["epoch"] = epoch + 1
        state["history"].append({"epoch": epoch + 1, "loss": float(np.mean(losses)), "spent_s": state["spent"],
                                 "val": metrics})
        improved = state["best"] is None or metrics[SELECTION_METRIC] < state["best"][SELECTION_METRIC]
        if improved:
            state["best"] = metrics
        save_epoch(run_dir, net, meta_for(epoch + 1, metrics), ["best.pt"] if improved else [], train_state=state,
                   optimizer=optimizer.state_dict())
        tqdm.write(f"refiner epoch {epoch + 1}: loss {np.mean(losses):.3f}, val x-error {metrics[SELECTION_METRIC]:.2f} px, "
                   f"0-1 px P_w {metrics['bin_0_1.P_w']:.1%} P_r1 {metrics['bin_0_1.P_r1']:.1%} "
                   f"P_r2 {metrics['bin_0_1.P_r2']:.1%}, {state['spent'] / 60:.1f} min" + ("  (best)" if improved else ""),
                   file=sys.stderr)
    if config.export:
        export_weights(run_dir / "best.pt", config.export, half=False)
    return run_dir / "best.pt"


def parse(argv: list[str]) -> TrainRefinerConfig:
    """Command line (key=value overrides of TrainRefinerConfig) -> config."""
    parser = argparse.ArgumentParser(
        prog="python -m benchbench.train refiner=patch",
        description="Train the patch refiner on a dataset's crops from centres near the truth, with a motion term on "
        "swing-set pairs; keeps the best epoch (validation x-error) as <run_dir>/best.pt. Resumes from "
        "<run_dir>/last.pt when the options are the same.",
        epilog="Keys: " + ", ".join(f"{k} (default {v!r})" for k, v in asdict(TrainRefinerConfig()).items()),
    )
    parser.add_argument("overrides", nargs="*", help="key=value, e.g. patch=80 max_minutes=40 dataset.seed=3")
    args = parser.parse_args(argv)
    merged = OmegaConf.merge(OmegaConf.structured(TrainRefinerConfig), OmegaConf.from_dotlist(args.overrides))
    config: TrainRefinerConfig = OmegaConf.to_object(merged)  # type: ignore[assignment]
    if config.refiner != "patch":
        parser.error(f"only refiner=patch is trainable, got refiner={config.refiner}")
    return config


def main(argv: list[str] | None = None) -> int:
    """Train and print where the best checkpoint is."""
    args = list(sys.argv[1:] if argv is None else argv)
    print(train(parse(args), command="python -m benchbench.train " + " ".join(args)))
    return 0
