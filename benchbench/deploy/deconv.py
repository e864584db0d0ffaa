"""Transposed convolutions rewritten as ordinary convolutions plus depth-to-space, for export.

A stride-s transposed convolution whose kernel is a multiple of s computes each of the s²
output phases (output pixels (s·m + a, s·n + b)) as an ordinary convolution of the input with a
(k/s)×(k/s) slice of its kernel. `SubPixelConvTranspose` does exactly that: one convolution per
phase on a shifted window of the padded input, the phases interleaved by a depth-to-space
rearrangement. The multiply-adds are the transposed convolution's true count, and every
backend's int8 convolution kernels apply (ONNX Runtime's CPU provider has no int8 transposed
convolution). A batch norm and ReLU that follow it are folded in (eval statistics), and so is a
1×1 convolution after them (a heatmap layer): it runs on each phase before the interleave, which
then moves its few output channels instead of the stage's wide ones.
"""

from __future__ import annotations

import copy

import torch
from torch import nn


def phase_geometry(kernel: int, stride: int, padding: int) -> list[tuple[list[int], int]]:
    """Per output phase a: (kernel taps in window order, window start relative to the output index m)."""
    taps = kernel // stride
    phases = []
    for a in range(stride):
        residue, quotient = (a + padding) % stride, (a + padding) // stride
        # output s·m + a takes input m + quotient − t through kernel tap residue + s·t, t = 0..taps−1;
        # a window over inputs m + start .. m + start + taps − 1 visits t from taps − 1 down to 0
        window = [residue + stride * (taps - 1 - u) for u in range(taps)]
        phases.append((window, quotient - taps + 1))
    return phases


def pointwise(layer: nn.Module) -> bool:
    """True for a 1×1 convolution of stride 1 without padding or groups: it commutes with depth-to-space."""
    return (isinstance(layer, nn.Conv2d) and layer.kernel_size == (1, 1) and layer.stride == (1, 1)
            and layer.padding == (0, 0) and layer.dilation == (1, 1) and layer.groups == 1)


def convertible(layer: nn.Module) -> bool:
    """True for a 2-D transposed conv this rewrite handles: groups 1, dilation 1, kernel a multiple of stride,
    output exactly stride × input."""
    if not isinstance(layer, nn.ConvTranspose2d) or layer.groups != 1 or layer.dilation != (1, 1):
        return False
    for k, s, p, op in zip(layer.kernel_size, layer.stride, layer.padding, layer.output_padding):
        if k % s or k - 2 * p + op != s:
            return False
    return True


class SubPixelConvTranspose(nn.Module):
    """A ConvTranspose2d (with an optional following BatchNorm2d, ReLU and 1×1 Conv2d) as s² phase convs +
    depth-to-space."""

    def __init__(self, layer: nn.ConvTranspose2d, norm: nn.BatchNorm2d | None = None, relu: bool = False,
                 after: nn.Conv2d | None = None) -> None:
        super().__init__()
        if not convertible(layer):
            raise ValueError(f"{layer} cannot be rewritten (needs groups 1, dilation 1, kernel a multiple of "
                             "stride and output = stride × input)")
        weight = layer.weight.detach()  # C_in × C_out × kH × kW
        bias = layer.bias.detach() if layer.bias is not None else torch.zeros(weight.shape[1])
        if norm is not None:
            scale = norm.weight.detach() / torch.sqrt(norm.running_var + norm.eps)
            weight = weight * scale[None, :, None, None]
            bias = (bias - norm.running_mean) * scale + norm.bias.detach()
        (kh, kw), (sh, sw), (ph, pw) = layer.kernel_size, layer.stride, layer.padding
        if sh != sw:
            raise ValueError(f"{layer}: depth-to-space needs the same stride along both axes")
        rows, cols = phase_geometry(kh, sh, ph), phase_geometry(kw, sw, pw)
        taps = (kh // sh, kw // sw)
        if after is not None and not pointwise(after):
            raise ValueError(f"{after} is not a 1×1 convolution of stride 1 without padding or groups")
        self.stride = (sh, sw)
        self.relu = relu
        self.after = after
        self.channels = after.out_channels if after is not None else weight.shape[1]
        self.pads: list[tuple[int, int, int, int]] = []
        self.phases = nn.ModuleList()
        for taps_r, start_r in rows:
            for taps_c, start_c in cols:
                conv = nn.Conv2d(weight.shape[0], weight.shape[1], taps)
                kernel = weight[:, :, taps_r][:, :, :, taps_c]
                conv.weight.data = kernel.permute(1, 0, 2, 3).contiguous()
                conv.bias.data = bias.clone()
                self.phases.append(conv)
                # the window of output m starts at input m + start: pad (or crop, if negative) so that a
                # valid convolution gives exactly one output per input position
                self.pads.append((-start_c, start_c + taps[1] - 1, -start_r, start_r + taps[0] - 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        outputs = []
        exporting = torch.onnx.is_in_onnx_export()
        for conv, pad in zip(self.phases, self.pads):
            # eager calls the conv module (so hooks, e.g. the MAC counter, see it); export emits one padded Conv
            out = PaddedConv.apply(x, conv.weight, conv.bias, pad) if exporting else conv(nn.functional.pad(x, pad))
            out = torch.relu(out) if self.relu else out
            outputs.append(self.after(out) if self.after is not None else out)
        # phase p = a·s + b of channel c at channel c·s² + p: the layout a grouped interleave takes
        return InterleavePhases.apply(torch.stack(outputs, dim=2).flatten(1, 2), self.stride[0], self.channels)


class PaddedConv(torch.autograd.Function):
    """A stride-1 convolution after padding (left, right, top, bottom), exported as one ONNX Conv with
    those (asymmetric) pads where none is negative, so that no Pad node sits between quantised convs."""

    @staticmethod
    def forward(ctx: object, x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor,
                pad: tuple[int, int, int, int]) -> torch.Tensor:
        return nn.functional.conv2d(nn.functional.pad(x, pad), weight, bias)

    @staticmethod
    def symbolic(g: object, x: object, weight: object, bias: object, pad: tuple[int, int, int, int]) -> object:
        left, right, top, bottom = pad
        if min(pad) < 0:
            return g.op("Conv", g.op("Pad", x, g.op("Constant", value_t=torch.tensor([0, 0, top, left, 0, 0, bottom, right]))),
                        weight, bias)
        return g.op("Conv", x, weight, bias, pads_i=[top, left, bottom, right])


NARROW_INTERLEAVE = 16
"""Interleaves of at most this many channels are exported as DepthToSpace (see InterleavePhases)."""


class InterleavePhases(torch.autograd.Function):
    """Channel c·s² + a·s + b to pixel (s·h + a, s·w + b) of channel c (depth-to-space, CRD order).

    Exported as a depthwise transposed convolution with one-hot s×s kernels, stride s: the same
    rearrangement, which ONNX Runtime's CPU provider runs 2–3× faster than its DepthToSpace. A few
    channels (a folded heatmap layer's) cost nothing either way and are exported as DepthToSpace,
    which int8 quantisation, unlike a convolution, leaves alone.
    """

    @staticmethod
    def forward(ctx: object, x: torch.Tensor, block: int, channels: int) -> torch.Tensor:
        n, _, h, w = x.shape
        phases = x.reshape(n, channels, block, block, h, w)
        return phases.permute(0, 1, 4, 2, 5, 3).reshape(n, channels, h * block, w * block)

    @staticmethod
    def symbolic(g: object, x: object, block: int, channels: int) -> object:
        if channels <= NARROW_INTERLEAVE:
            return g.op("DepthToSpace", x, blocksize_i=block, mode_s="CRD")
        kernels = one_hot_kernels(channels * block * block, block)
        return g.op("ConvTranspose", x, g.op("Constant", value_t=kernels),
                    group_i=channels, kernel_shape_i=[block, block], strides_i=[block, block])


def one_hot_kernels(channels: int, block: int) -> torch.Tensor:
    """ConvTranspose weights (channels × 1 × block × block) that put input channel c·s² + a·s + b at tap (a, b)."""
    kernels = torch.zeros(channels, 1, block, block)
    phase = torch.arange(channels) % (block * block)
    kernels[torch.arange(channels), 0, phase // block, phase % block] = 1.0
    return kernels


def rewrite_transposed_convs(network: nn.Module, example: torch.Tensor | None = None) -> nn.Module:
    """A copy of `network` (eval) with every convertible ConvTranspose2d as a SubPixelConvTranspose.

    Inside nn.Sequential containers a directly following BatchNorm2d and ReLU are folded in. Given an
    example input, so is a 1×1 Conv2d after them, in the containers a forward pass on `example` calls
    as a whole: there nothing can come between the two (a network that steps through a container's
    layers itself, adding skips between them, keeps them apart).
    """
    copied = copy.deepcopy(network).eval()
    _rewrite(copied, whole_sequentials(copied, example) if example is not None else set())
    return copied


def whole_sequentials(network: nn.Module, example: torch.Tensor) -> set[int]:
    """The ids of the nn.Sequential containers that a forward pass of `network` on `example` calls as a whole."""
    called: set[int] = set()
    containers = [module for module in network.modules() if isinstance(module, nn.Sequential)]
    handles = [module.register_forward_hook(lambda module, args, out: called.add(id(module))) for module in containers]
    try:
        with torch.no_grad():
            network(example)
    finally:
        for handle in handles:
            handle.remove()
    return called


def _rewrite(module: nn.Module, whole: set[int]) -> None:
    """Replace convertible transposed convs among `module`'s children, recursively."""
    if isinstance(module, nn.Sequential):
        children = list(module)
        index = 0
        while index < len(children):
            layer = children[index]
            if convertible(layer):
                norm = children[index + 1] if index + 1 < len(children) and isinstance(children[index + 1], nn.BatchNorm2d) else None
                after = index + (2 if norm is not None else 1)
                relu = after < len(children) and type(children[after]) is nn.ReLU
                end = after + (1 if relu else 0)
                conv = children[end] if id(module) in whole and end < len(children) and pointwise(children[end]) else None
                end += 1 if conv is not None else 0
                module[index] = SubPixelConvTranspose(layer, norm, relu, conv)
                for folded in range(index + 1, end):
                    module[folded] = nn.Identity()
                index = end
                continue
            _rewrite(layer, whole)
            index += 1
        return
    for name, child in module.named_children():
        if convertible(child):
            setattr(module, name, SubPixelConvTranspose(child))
        else:
            _rewrite(child, whole)
