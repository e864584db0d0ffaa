"""Parameters, multiply-adds and FLOPs of a network per image, counted by forward hooks.

What is counted, per image at the given input shape:
- convolutions: every output element costs (C_in / groups) · prod(kernel) multiply-adds;
- transposed convolutions: every INPUT element is scattered through (C_out / groups) · prod(kernel)
  weights. Counting them like a convolution over their output (as the counter behind the
  paper's Tab. 5 did) charges a stride-s transposed conv s² times its true cost;
- linear layers: in_features multiply-adds per output element;
- normalisation layers (BatchNorm, GroupNorm, LayerNorm, InstanceNorm):
  NORM_MACS_PER_ELEMENT per element.
Functional arithmetic outside these modules (activations, SE gating, the soft-argmax decode)
is not counted; in the detectors here it is well under 1% of the total.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import nn

from benchbench.core.contracts import Detector, LearnedDetector, Refiner

NORM_MACS_PER_ELEMENT = 2
"""Normalisation as evaluated unfused, (x − mean) · (gamma / std) + beta: two multiply-adds per
element. This is the usual convention (thop's) and the one behind the true figures of
the authors' code (1.43 G for LightPointNet, 7.25 G for PoseResNet-50)."""

NORM_TYPES: tuple[type[nn.Module], ...] = (
    nn.modules.batchnorm._BatchNorm,
    nn.GroupNorm,
    nn.LayerNorm,
    nn.modules.instancenorm._InstanceNorm,
)


def conv_macs(module: nn.modules.conv._ConvNd, inputs: torch.Tensor, output: torch.Tensor) -> int:
    """Multiply-adds of one (transposed) convolution call."""
    kernel = math.prod(module.kernel_size)
    if module.transposed:
        return inputs.numel() * (module.out_channels // module.groups) * kernel
    return output.numel() * (module.in_channels // module.groups) * kernel


def paper_counter_conv_macs(module: nn.modules.conv._ConvNd, inputs: torch.Tensor, output: torch.Tensor) -> int:
    """Multiply-adds as the paper's counter charged them: transposed convs like convs over their output."""
    if module.transposed:
        return output.numel() * (module.in_channels // module.groups) * math.prod(module.kernel_size)
    return conv_macs(module, inputs, output)


def layer_macs(module: nn.Module, inputs: torch.Tensor, output: torch.Tensor, paper_counter: bool = False) -> int:
    """Multiply-adds of one call of a leaf module (0 for modules that are not counted)."""
    if isinstance(module, nn.modules.conv._ConvNd):
        return (paper_counter_conv_macs if paper_counter else conv_macs)(module, inputs, output)
    if isinstance(module, nn.Linear):
        return output.numel() * module.in_features
    if isinstance(module, NORM_TYPES):
        return NORM_MACS_PER_ELEMENT * output.numel()
    return 0


def count_params(module: nn.Module) -> int:
    """Number of parameters (shared ones once)."""
    return sum(p.numel() for p in module.parameters())


def count_complexity(module: nn.Module, input_shape: tuple[int, ...] = (1, 3, 256, 256)) -> dict[str, float]:
    """params, macs, flops (= 2 × macs) and the paper counter's macs, per image at `input_shape`."""
    totals = {"true": 0, "paper": 0}

    def hook(layer: nn.Module, args: tuple[Any, ...], output: Any) -> None:
        if not args or not isinstance(args[0], torch.Tensor) or not isinstance(output, torch.Tensor):
            return
        totals["true"] += layer_macs(layer, args[0], output)
        totals["paper"] += layer_macs(layer, args[0], output, paper_counter=True)

    counted = (nn.modules.conv._ConvNd, nn.Linear) + NORM_TYPES
    handles = [m.register_forward_hook(hook) for m in module.modules() if isinstance(m, counted)]
    first = next(module.parameters(), None)
    example = torch.zeros(input_shape, dtype=first.dtype if first is not None else torch.float32,
                          device=first.device if first is not None else "cpu")
    was_training = module.training
    try:
        # eval: a counting pass must not update batch-norm statistics
        module.eval()
        with torch.no_grad():
            module(example)
    finally:
        module.train(was_training)
        for handle in handles:
            handle.remove()
    per_image = 1.0 / input_shape[0]
    macs = totals["true"] * per_image
    return {
        "params": float(count_params(module)),
        "macs": macs,
        "flops": 2.0 * macs,
        "macs.paper_counter": totals["paper"] * per_image,
    }


def detector_complexity(detector: Detector) -> dict[str, float]:
    """params / macs / flops per image of a detector: its network's at 1×3×H×W of input_size, else its own."""
    if isinstance(detector, LearnedDetector):
        width, height = detector.input_size or (256, 256)
        return count_complexity(detector.network(), (1, 3, height, width))
    return detector.complexity()


def pipeline_complexity(detector: Detector, refiner: Refiner) -> dict[str, float]:
    """The detector's figures with the refiner's added to them, and the refiner's own as refiner.<figure>."""
    figures = detector_complexity(detector)
    own = refiner.complexity()
    for key, value in own.items():
        figures[key] = figures.get(key, 0.0) + value
        figures[f"refiner.{key}"] = value
    return figures
