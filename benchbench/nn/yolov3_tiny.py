"""YOLOv3-tiny of the paper's Tab. 1 (one class, two scales, three anchors each), built from a layer table.

The table LAYERS is the architecture as data, row for row as Tab. 1 (layer index = position):
the 13-layer Darknet feature extractor (0–12) at 416×416 input, the first YOLO scale at 13×13
(13–16) and the second at 26×26 (17–23). Besides the network: decoding its raw outputs to boxes,
non-maximum suppression, and the YOLOv3 training loss.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn


@dataclass(frozen=True)
class Layer:
    """One row of Tab. 1: type, filters, kernel size, stride, and the layers a route or YOLO refers to."""

    kind: str
    """'conv', 'maxpool', 'yolo', 'route' or 'upsample'."""
    filters: int = 0
    size: int = 0
    stride: int = 1
    refs: tuple[int, ...] = ()
    """route: the layers whose outputs are concatenated; yolo: the anchor indices of this scale."""
    linear: bool = False
    """conv without batch norm and activation (the prediction convs, with bias)."""


NUM_ANCHORS_PER_SCALE = 3
NUM_CLASSES = 1
PREDICTION_FILTERS = NUM_ANCHORS_PER_SCALE * (5 + NUM_CLASSES)
"""18: x, y, w, h, objectness and one class score per anchor."""

LAYERS: tuple[Layer, ...] = (
    Layer("conv", 16, 3, 1),                           # 0
    Layer("maxpool", size=2, stride=2),                # 1
    Layer("conv", 32, 3, 1),                           # 2
    Layer("maxpool", size=2, stride=2),                # 3
    Layer("conv", 64, 3, 1),                           # 4
    Layer("maxpool", size=2, stride=2),                # 5
    Layer("conv", 128, 3, 1),                          # 6
    Layer("maxpool", size=2, stride=2),                # 7
    Layer("conv", 256, 3, 1),                          # 8
    Layer("maxpool", size=2, stride=2),                # 9
    Layer("conv", 512, 3, 1),                          # 10
    Layer("maxpool", size=2, stride=1),                # 11
    Layer("conv", 1024, 3, 1),                         # 12
    Layer("conv", 256, 1, 1),                          # 13
    Layer("conv", 512, 3, 1),                          # 14
    Layer("conv", PREDICTION_FILTERS, 1, 1, linear=True),  # 15
    Layer("yolo", refs=(3, 4, 5)),                     # 16: 13×13, the large anchors
    Layer("route", refs=(13,)),                        # 17
    Layer("conv", 128, 1, 1),                          # 18
    Layer("upsample", stride=2),                       # 19
    Layer("route", refs=(19, 8)),                      # 20
    Layer("conv", 256, 3, 1),                          # 21
    Layer("conv", PREDICTION_FILTERS, 1, 1, linear=True),  # 22
    Layer("yolo", refs=(0, 1, 2)),                     # 23: 26×26, the small anchors
)

INPUT_SIZE = 416
DEFAULT_ANCHORS: tuple[tuple[float, float], ...] = (
    (10, 14), (23, 27), (37, 58), (81, 82), (135, 169), (344, 319),
)
"""YOLOv3-tiny's anchors (w, h) in pixels of the 416×416 input; a trained checkpoint stores its own."""


def resize_frame(image: np.ndarray, size: int = INPUT_SIZE) -> np.ndarray:
    """A full RGB frame resized to the network's size×size input (aspect ratio not kept, as in the paper)."""
    return cv2.resize(image, (size, size), interpolation=cv2.INTER_AREA)


class _SamePadMaxPool(nn.Module):
    """2×2 max pool of stride 1 that keeps the size (Darknet pads right and bottom)."""

    def __init__(self, size: int) -> None:
        super().__init__()
        self.size = size

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.max_pool2d(F.pad(x, (0, self.size - 1, 0, self.size - 1), mode="replicate"), self.size, 1)


def _conv(cin: int, layer: Layer) -> nn.Module:
    """Conv (+ batch norm + leaky ReLU 0.1 unless linear) of one table row."""
    conv = nn.Conv2d(cin, layer.filters, layer.size, layer.stride, layer.size // 2, bias=layer.linear)
    if layer.linear:
        # Objectness starts near 0.01 so that the background cells do not swamp the first steps.
        with torch.no_grad():
            conv.bias.zero_()
            conv.bias[4 :: 5 + NUM_CLASSES] = -4.6
        return conv
    return nn.Sequential(conv, nn.BatchNorm2d(layer.filters), nn.LeakyReLU(0.1, inplace=True))


class YoloV3Tiny(nn.Module):
    """The network of a layer table; forward gives the raw outputs of each YOLO layer (N×18×S×S)."""

    def __init__(self, layers: tuple[Layer, ...] = LAYERS, in_channels: int = 3) -> None:
        super().__init__()
        self.layers = layers
        self.blocks = nn.ModuleList()
        channels: list[int] = []
        cin = in_channels
        for layer in layers:
            if layer.kind == "conv":
                block: nn.Module = _conv(cin, layer)
                cin = layer.filters
            elif layer.kind == "maxpool":
                block = nn.MaxPool2d(layer.size, layer.stride) if layer.stride > 1 else _SamePadMaxPool(layer.size)
            elif layer.kind == "upsample":
                block = nn.Upsample(scale_factor=layer.stride, mode="nearest")
            elif layer.kind == "route":
                block = nn.Identity()
                cin = sum(channels[i] for i in layer.refs)
            elif layer.kind == "yolo":
                block = nn.Identity()
            else:
                raise ValueError(f"unknown layer type {layer.kind!r}")
            self.blocks.append(block)
            channels.append(cin)

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        outputs: list[torch.Tensor] = []
        heads: list[torch.Tensor] = []
        for layer, block in zip(self.layers, self.blocks):
            if layer.kind == "route":
                x = torch.cat([outputs[i] for i in layer.refs], dim=1)
            elif layer.kind == "yolo":
                heads.append(x)
            else:
                x = block(x)
            outputs.append(x)
        return heads

    def anchor_masks(self) -> list[tuple[int, ...]]:
        """Anchor indices of each YOLO layer, in the order forward returns them."""
        return [layer.refs for layer in self.layers if layer.kind == "yolo"]


def _split(raw: torch.Tensor) -> torch.Tensor:
    """N×(A·6)×S×S -> N×A×S×S×6."""
    n, _, s, _ = raw.shape
    return raw.view(n, NUM_ANCHORS_PER_SCALE, 5 + NUM_CLASSES, s, s).permute(0, 1, 3, 4, 2)


def decode(
    heads: list[torch.Tensor], anchors: torch.Tensor, masks: list[tuple[int, ...]], input_size: int = INPUT_SIZE
) -> torch.Tensor:
    """Raw YOLO outputs -> N×K×5 candidates (cx, cy, w, h in input pixels, score = objectness·class)."""
    candidates = []
    for raw, mask in zip(heads, masks):
        p = _split(raw.float())
        s = p.shape[2]
        stride = input_size / s
        grid_y, grid_x = torch.meshgrid(torch.arange(s), torch.arange(s), indexing="ij")
        cx = (torch.sigmoid(p[..., 0]) + grid_x) * stride
        cy = (torch.sigmoid(p[..., 1]) + grid_y) * stride
        wh = anchors[list(mask)].view(1, -1, 1, 1, 2)
        w = torch.exp(p[..., 2].clamp(max=8)) * wh[..., 0]
        h = torch.exp(p[..., 3].clamp(max=8)) * wh[..., 1]
        score = torch.sigmoid(p[..., 4]) * torch.sigmoid(p[..., 5])
        candidates.append(torch.stack([cx, cy, w, h, score], dim=-1).reshape(p.shape[0], -1, 5))
    return torch.cat(candidates, dim=1)


def box_iou_cxcywh(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of every box in a (M×4) with every box in b (K×4), boxes as cx, cy, w, h."""
    a1, a2 = a[:, None, :2] - a[:, None, 2:] / 2, a[:, None, :2] + a[:, None, 2:] / 2
    b1, b2 = b[None, :, :2] - b[None, :, 2:] / 2, b[None, :, :2] + b[None, :, 2:] / 2
    inter = np.clip(np.minimum(a2, b2) - np.maximum(a1, b1), 0, None).prod(-1)
    union = a[:, None, 2:].prod(-1) + b[None, :, 2:].prod(-1) - inter
    return inter / np.maximum(union, 1e-9)


def nms(candidates: np.ndarray, score_threshold: float, iou_threshold: float) -> np.ndarray:
    """Objectness thresholding then greedy non-maximum suppression: kept rows (cx, cy, w, h, score), best first."""
    kept_rows = candidates[candidates[:, 4] >= score_threshold]
    order = kept_rows[np.argsort(-kept_rows[:, 4])]
    kept: list[np.ndarray] = []
    while len(order):
        best, order = order[0], order[1:]
        kept.append(best)
        if len(order):
            order = order[box_iou_cxcywh(best[None, :4], order[:, :4])[0] < iou_threshold]
    return np.stack(kept) if kept else np.zeros((0, 5), dtype=candidates.dtype)


def yolo_loss(
    heads: list[torch.Tensor],
    targets: torch.Tensor,
    anchors: torch.Tensor,
    masks: list[tuple[int, ...]],
    input_size: int = INPUT_SIZE,
    ignore_iou: float = 0.5,
) -> torch.Tensor:
    """YOLOv3 loss for one box per image: targets N×4 (cx, cy, w, h in input pixels).

    Each box is assigned to the anchor (of all scales) whose shape fits it best, in the cell holding
    its centre: BCE on the centre offsets, squared error on log width/height, BCE on objectness and
    class there; BCE towards 0 on the objectness of all other predictions except those already
    overlapping the box by more than `ignore_iou`.
    """
    n = targets.shape[0]
    inter = torch.minimum(targets[:, None, 2:], anchors[None]).prod(-1)
    shape_iou = inter / (targets[:, None, 2:].prod(-1) + anchors[None].prod(-1) - inter)
    best_anchor = shape_iou.argmax(dim=1)
    total = heads[0].new_zeros(())
    for raw, mask in zip(heads, masks):
        p = _split(raw.float())
        s = p.shape[2]
        stride = input_size / s
        mask_t = torch.tensor(mask)
        obj_target = torch.zeros(p.shape[:4])
        # Predictions already on the box are not pushed towards background.
        with torch.no_grad():
            pred = decode([raw.detach()], anchors, [mask], input_size)[..., :4].view(n, -1, 4).numpy()
            ious = np.stack([box_iou_cxcywh(pred[i], targets[i : i + 1].numpy())[:, 0] for i in range(n)])
            ignore = torch.from_numpy(ious > ignore_iou).view(p.shape[:4])
        noobj_weight = (~ignore).float()
        for i in range(n):
            hit = (mask_t == best_anchor[i]).nonzero()
            if len(hit) == 0:
                continue
            a = int(hit[0, 0])
            gx, gy = targets[i, 0] / stride, targets[i, 1] / stride
            cx, cy = int(gx.clamp(0, s - 1)), int(gy.clamp(0, s - 1))
            cell = p[i, a, cy, cx]
            anchor = anchors[best_anchor[i]]
            total = total + F.binary_cross_entropy_with_logits(cell[0], gx - cx) \
                + F.binary_cross_entropy_with_logits(cell[1], gy - cy) \
                + (cell[2] - torch.log(targets[i, 2] / anchor[0])) ** 2 \
                + (cell[3] - torch.log(targets[i, 3] / anchor[1])) ** 2 \
                + F.binary_cross_entropy_with_logits(cell[5], torch.ones(()))
            obj_target[i, a, cy, cx] = 1.0
            noobj_weight[i, a, cy, cx] = 1.0
        total = total + (
            F.binary_cross_entropy_with_logits(p[..., 4], obj_target, weight=noobj_weight, reduction="sum")
        )
    return total / n
