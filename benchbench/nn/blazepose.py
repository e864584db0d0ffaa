"""BlazePose-style hybrid (Bazarevsky et al.) as the paper's baseline: heatmap branch + regression branch.

The heatmap branch is PoseResNet-50's (backbone and deconv head). The regression branch has its
own copies of ResNet stages 2–4, fed by the backbone's stage outputs and the decoder's 64×64
features (with stop-gradient, as BlazePose), then two strided 3×3 convs, global pooling and a
linear layer to 2 coordinates per point. Training is in two stages (Sect. 4.3): first the heatmap
branch with heatmap MSE, then the heatmap branch frozen and the regression branch trained alone;
at inference the regression branch gives the points.
"""

from __future__ import annotations

import torch
from torch import nn

from benchbench.core.keypoints import CROP_SIZE
from benchbench.nn.layers import conv_bn_act, deconv_head
from benchbench.nn.poseresnet import PoseResNet
from benchbench.nn.resnet import EXPANSION, RESNET50_STAGES, ResNet50Trunk, resnet_stage

REGRESSION_WIDTH = 448
"""Channels of the two strided convs after the regression branch's stage 4."""


class BlazePose(nn.Module):
    """forward: points (N, 3, 2) in input pixels from the regression branch."""

    grows_from = PoseResNet
    """The heatmap branch is a PoseResNet's, parameter for parameter: a trained PoseResNet
    checkpoint fills it (`init=` of benchbench.train), so stage 1 can be skipped."""

    def __init__(self, points: int = 3, deconv_width: int = 256, reg_width: int = REGRESSION_WIDTH,
                 input_size: int = CROP_SIZE) -> None:
        super().__init__()
        self.points = points
        self.input_size = input_size
        self.backbone = ResNet50Trunk()
        self.head = deconv_head(self.backbone.out_channels, deconv_width, 3, points)
        # The regression branch starts from stage 1's 64×64×256 output, the size of the decoder's features.
        cin = RESNET50_STAGES[0][0] * EXPANSION
        assert cin == deconv_width, "decoder features must match stage 1's width to be added"
        stages = []
        for width, blocks, stride in RESNET50_STAGES[1:]:
            stages.append(resnet_stage(cin, width, blocks, stride))
            cin = width * EXPANSION
        self.reg_stages = nn.ModuleList(stages)
        self.reg_tail = nn.Sequential(
            conv_bn_act(cin, reg_width, 3, 2),
            conv_bn_act(reg_width, reg_width, 3, 2),
            nn.AdaptiveAvgPool2d(1),
            nn.Flatten(),
        )
        self.reg_out = nn.Linear(reg_width, 2 * points)

    def after_growing(self) -> None:
        """Start the regression branch's stages 2–4 as copies of the heatmap branch's trained ones."""
        # A PoseResNet fills the heatmap branch; stages trained on the crops give the regression
        # branch features to start from where random ones would need their own epochs on a CPU.
        for own, trained in zip(self.reg_stages, self.backbone.stages[1:]):
            own.load_state_dict(trained.state_dict())

    def heatmap_branch(self) -> list[nn.Module]:
        """Modules of the heatmap branch (stage 1 trains them; stage 2 freezes them)."""
        return [self.backbone, self.head]

    def regression_branch(self) -> list[nn.Module]:
        """Modules of the regression branch (trained in stage 2)."""
        return [self.reg_stages, self.reg_tail, self.reg_out]

    def heatmaps(self, x: torch.Tensor) -> torch.Tensor:
        """Raw 64×64 heatmaps of the heatmap branch."""
        return self.head(self.backbone(x)[-1])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        feats = self.backbone(x)
        decoder_features = self.head[:-1](feats[-1])
        # Stop-gradient: the regression branch never changes the heatmap branch.
        y = feats[0].detach() + decoder_features.detach()
        for stage, skip in zip(self.reg_stages, feats[1:]):
            y = stage(y) + skip.detach()
        offsets = self.reg_out(self.reg_tail(y)).reshape(-1, self.points, 2)
        # Outputs are normalised: 0 is the image centre (pixel (size − 1) / 2), ±0.5 its edges.
        return (self.input_size - 1) / 2.0 + self.input_size * offsets
