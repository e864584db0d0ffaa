"""Training objectives: what a detector's network learns from crops and their points, in one or more stages.

A detector class names its objective (`objective = "integral"`); OBJECTIVES maps the name to the
objective object, which checks the network has what its losses call and gives the stages' losses on a batch.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Callable, ClassVar

import numpy as np
import torch
from torch import nn

from benchbench.core.keypoints import CROP_SIZE, HEATMAP_STRIDE, pixel_to_cell
from benchbench.nn.decode import ArgmaxDecoder
from benchbench.training.profiles import TrainProfile


def gaussian_targets(keypoints: torch.Tensor, size: int, sigma: float) -> torch.Tensor:
    """Heatmap targets (N, 3, size, size): a unit Gaussian of `sigma` cells at each point's cell."""
    cells = torch.as_tensor(np.asarray(pixel_to_cell(keypoints.numpy(), HEATMAP_STRIDE)))
    grid = torch.arange(size, dtype=torch.float32)
    gx = torch.exp(-((grid - cells[..., 0:1]) ** 2) / (2 * sigma**2))
    gy = torch.exp(-((grid - cells[..., 1:2]) ** 2) / (2 * sigma**2))
    return gy[..., :, None] * gx[..., None, :]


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


@dataclass(frozen=True)
class LossOptions:
    """The objectives' knobs: Gaussian target width and the integral models' heatmap regulariser."""

    sigma: float
    heatmap_weight: float
    """Their defaults are the training config's `sigma` and `heatmap_weight`, the one place they are set."""


Loss = Callable[[nn.Module, torch.Tensor, torch.Tensor], torch.Tensor]
"""(network, input batch, true points N×3×2 px) -> scalar loss."""


@dataclass
class ObjectiveStage:
    """One stage of an objective: its loss, what it trains and freezes, how it predicts points for validation."""

    name: str
    loss: Loss
    trainable: Callable[[nn.Module], list[nn.Module]]
    frozen: Callable[[nn.Module], list[nn.Module]]
    predict: Callable[[nn.Module, torch.Tensor], torch.Tensor]
    epochs: int


def whole(net: nn.Module) -> list[nn.Module]:
    """The whole network."""
    return [net]


def nothing(net: nn.Module) -> list[nn.Module]:
    """No module."""
    return []


def forward(net: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """The network's own points."""
    return net(x)


class Objective(ABC):
    """How a network learns: its stages, each with a loss on a batch; `requires` names the network methods they call."""

    requires: ClassVar[tuple[str, ...]] = ()
    points_have_gradient: ClassVar[bool] = False
    """Whether the network's own points (`net(x)`) carry a gradient in every stage, as the motion term needs."""

    def __init__(self, options: LossOptions) -> None:
        self.options = options

    def check(self, net: nn.Module, detector: str) -> None:
        """TypeError naming the detector, its network class and the methods the objective needs that it lacks."""
        missing = [name for name in self.requires if not callable(getattr(net, name, None))]
        if missing:
            raise TypeError(f"detector {detector!r}: its network {type(net).__name__} lacks {', '.join(missing)}, "
                            f"which the {type(self).__name__} objective calls")

    @abstractmethod
    def stages(self, profile: TrainProfile) -> list[ObjectiveStage]:
        """The stages for a profile (their epochs)."""


class IntegralObjective(Objective):
    """Integral L1 loss on normalised coordinates, plus `heatmap_weight` × heatmap_kl where weighted.

    The regulariser (DSNT, Nibali et al. 2018) gives every cell a gradient from the first step,
    where the L1 term alone only moves the softmax's centre of mass; its optimum is the same point.
    """

    requires = ("heatmaps", "decode")
    points_have_gradient = True

    def loss(self, net: nn.Module, x: torch.Tensor, keypoints: torch.Tensor) -> torch.Tensor:
        """The loss of a batch."""
        if not self.options.heatmap_weight:
            return coordinate_l1(net(x), keypoints)
        logits = net.heatmaps(x).float()
        return (coordinate_l1(net.decode(logits), keypoints)
                + self.options.heatmap_weight * heatmap_kl(logits, keypoints, self.options.sigma))

    def stages(self, profile: TrainProfile) -> list[ObjectiveStage]:
        """One stage of the whole network."""
        return [ObjectiveStage("integral", self.loss, whole, nothing, forward, profile.epochs)]


def heatmap_loss(net: nn.Module, x: torch.Tensor, keypoints: torch.Tensor, sigma: float) -> torch.Tensor:
    """Cross-entropy of each heatmap's softmax against a Gaussian target of `sigma` cells (heatmap_kl).

    The networks still decode by argmax of the raw maps, which the softmax leaves in place.
    """
    return heatmap_kl(net.heatmaps(x), keypoints, sigma)


class HeatmapObjective(Objective):
    """Heatmap cross-entropy against Gaussian targets (heatmap_loss); the network decodes its maps itself."""

    requires = ("heatmaps",)

    def loss(self, net: nn.Module, x: torch.Tensor, keypoints: torch.Tensor) -> torch.Tensor:
        """The loss of a batch."""
        return heatmap_loss(net, x, keypoints, self.options.sigma)

    def stages(self, profile: TrainProfile) -> list[ObjectiveStage]:
        """One stage of the whole network."""
        return [ObjectiveStage("heatmap", self.loss, whole, nothing, forward, profile.epochs)]


def heatmap_argmax(net: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """Points of a two-branch network's heatmap branch, decoded as PoseResNet's (argmax and quarter offset)."""
    return ArgmaxDecoder(quarter_offset=True).to(x.device)(net.heatmaps(x))


def heatmap_branch(net: nn.Module) -> list[nn.Module]:
    """The heatmap branch of a two-branch network."""
    return net.heatmap_branch()


def regression_branch(net: nn.Module) -> list[nn.Module]:
    """The regression branch of a two-branch network."""
    return net.regression_branch()


class TwoBranchObjective(Objective):
    """BlazePose's two stages (Sect. 4.3): the heatmap branch by heatmap_loss, then, with it frozen, the
    regression branch by L1 on its points."""

    requires = ("heatmaps", "heatmap_branch", "regression_branch")

    def heatmap(self, net: nn.Module, x: torch.Tensor, keypoints: torch.Tensor) -> torch.Tensor:
        """The first stage's loss of a batch."""
        return heatmap_loss(net, x, keypoints, self.options.sigma)

    def regression(self, net: nn.Module, x: torch.Tensor, keypoints: torch.Tensor) -> torch.Tensor:
        """The second stage's loss of a batch: L1 in normalised coordinates on the regressed points."""
        return coordinate_l1(net(x), keypoints)

    def stages(self, profile: TrainProfile) -> list[ObjectiveStage]:
        """The heatmap stage (`epochs`), then the regression stage (`stage2_epochs`)."""
        return [
            ObjectiveStage("heatmap", self.heatmap, heatmap_branch, regression_branch, heatmap_argmax, profile.epochs),
            ObjectiveStage("regression", self.regression, regression_branch, heatmap_branch, forward,
                           profile.stage2_epochs),
        ]


OBJECTIVES: dict[str, type[Objective]] = {
    "integral": IntegralObjective,
    "heatmap": HeatmapObjective,
    "blazepose": TwoBranchObjective,
}
"""The objectives by the name a detector class gives in its `objective`."""


def objective_of(detector: str, name: str, options: LossOptions) -> Objective:
    """The objective a detector class names; ValueError naming the detector and the objectives there are."""
    if name not in OBJECTIVES:
        raise ValueError(f"detector {detector!r} names the training objective {name!r}; "
                         f"there are {', '.join(sorted(OBJECTIVES))}")
    return OBJECTIVES[name](options)


def set_trainable(net: nn.Module, stage: ObjectiveStage) -> list[nn.Parameter]:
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
