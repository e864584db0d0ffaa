"""The four CNNs: parameter counts of the paper's Tab. 5, output shapes, and the decoders' mathematics."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from benchbench.core.keypoints import cell_to_pixel, pixel_to_cell
from benchbench.nn.blazepose import BlazePose
from benchbench.nn.decode import ArgmaxDecoder, IntegralDecoder
from benchbench.nn.checkpoints import CheckpointMeta, CheckpointMismatch, load_into, save_checkpoint
from benchbench.nn.lightpointnet import TAB2_BNECKS, LightPointNet, LightPointNetSkip
from benchbench.nn.poseresnet import PoseResNet
from benchbench.nn.receptionnet import ReceptionNet


def params(module: torch.nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


@pytest.mark.parametrize(
    "network, paper",
    [
        (LightPointNet, 2_859_643),  # measured on the public code; Tab. 5: 2.86 M
        (PoseResNet, 33_996_099),  # Tab. 5: 33.99 M
        (ReceptionNet, 5_966_371),  # Tab. 5: 5.97 M
        (BlazePose, 67_307_849),  # both branches, measured on the public code
    ],
)
def test_parameter_count_within_one_percent_of_the_paper(network: type, paper: int) -> None:
    count = params(network())
    print(f"{network.__name__}: {count:,} parameters (paper {paper:,}, {count / paper - 1:+.3%})")
    assert abs(count / paper - 1) < 0.01


def test_blazepose_backbone_and_heatmap_branch_is_tab5_count() -> None:
    net = BlazePose()
    heatmap_branch = sum(params(m) for m in net.heatmap_branch())
    regression_branch = sum(params(m) for m in net.regression_branch())
    assert abs(heatmap_branch / 34.00e6 - 1) < 0.01
    assert heatmap_branch + regression_branch == params(net)


def test_lightpointnet_follows_tab2() -> None:
    net = LightPointNet()
    blocks = list(net.encoder)[1:]
    assert len(blocks) == 11 == len(TAB2_BNECKS)
    # SE only where Tab. 2 says "true": block 2 and blocks 5–11, not 1, 3, 4.
    has_se = [not isinstance(b.se, torch.nn.Identity) for b in blocks]
    assert has_se == [False, True, False, False, True, True, True, True, True, True, True]
    assert [b.residual for b in blocks] == [False, False, True, False, True, True, False, True, False, True, True]
    x = torch.zeros(1, 3, 256, 256)
    assert net.encoder(x).shape == (1, 64, 8, 8)
    assert net.heatmaps(x).shape == (1, 3, 64, 64)


def test_a_lightpointnet_checkpoint_grows_into_the_skip_variant_unchanged(tmp_path) -> None:
    torch.manual_seed(0)
    parent = LightPointNet().eval()
    path = save_checkpoint(tmp_path / "lpn.pt", parent, CheckpointMeta("lightpointnet", "", (3, 256, 256)))
    grown = LightPointNetSkip()
    with pytest.raises(CheckpointMismatch, match="LightPointNet"):
        load_into(grown, path, (3, 256, 256))  # only training's init grows a network
    load_into(grown, path, (3, 256, 256), grow=True)
    x = torch.randn(2, 3, 256, 256)
    with torch.inference_mode():
        assert torch.equal(parent(x), grown.eval()(x))
    # the skips are where the variant differs: once non-zero, they move the points
    torch.nn.init.normal_(grown.skips[2].weight, std=0.1)
    with torch.inference_mode():
        assert not torch.allclose(parent(x), grown(x))
    assert params(grown) - params(parent) == (48 + 24 + 16 + 3) * 256


@pytest.mark.slow
def test_a_poseresnet_checkpoint_grows_into_blazepose_with_its_stages_in_the_regression_branch(tmp_path) -> None:
    torch.manual_seed(0)
    parent = PoseResNet().eval()
    path = save_checkpoint(tmp_path / "prn.pt", parent, CheckpointMeta("poseresnet", "", (3, 256, 256)))
    grown = BlazePose()
    load_into(grown, path, (3, 256, 256), grow=True)
    x = torch.randn(1, 3, 256, 256)
    with torch.inference_mode():
        assert torch.equal(parent.heatmaps(x), grown.eval().heatmaps(x))
    for own, trained in zip(grown.reg_stages, parent.backbone.stages[1:]):
        assert all(torch.equal(a, b) for a, b in zip(own.state_dict().values(), trained.state_dict().values()))


@pytest.mark.parametrize("network", [
    LightPointNet, LightPointNetSkip, ReceptionNet, pytest.param(PoseResNet, marks=pytest.mark.slow), pytest.param(BlazePose, marks=pytest.mark.slow),
])
def test_forward_returns_points_in_input_pixels(network: type) -> None:
    torch.manual_seed(0)
    net = network().eval()
    with torch.inference_mode():
        points = net(torch.randn(2, 3, 256, 256))
    assert points.shape == (2, 3, 2) and points.dtype == torch.float32
    assert torch.isfinite(points).all()
    # Heatmap decoders cannot leave the image; the regression branch starts near its centre.
    assert (points > -0.5).all() and (points < 255.5).all()


def gaussian_logits(centre_px: np.ndarray, sigma_cells: float = 1.5) -> torch.Tensor:
    """Log of a Gaussian heatmap (1, 3, 64, 64) peaking at the given (3, 2) pixel positions."""
    cells = np.asarray(pixel_to_cell(centre_px))
    grid = np.arange(64, dtype=np.float64)
    logits = np.stack([
        -((grid[None, :] - cx) ** 2 + (grid[:, None] - cy) ** 2) / (2 * sigma_cells**2) for cx, cy in cells
    ])
    return torch.from_numpy(logits[None].astype(np.float32))


def test_soft_argmax_recovers_a_sub_pixel_peak() -> None:
    rng = np.random.default_rng(7)
    decode = IntegralDecoder()
    for _ in range(20):
        truth = rng.uniform(40.0, 216.0, size=(3, 2)).astype(np.float32)
        points = decode(gaussian_logits(truth))[0].numpy()
        assert np.abs(points - truth).max() < 0.05


def test_soft_argmax_of_a_single_cell_is_its_centre() -> None:
    logits = torch.full((1, 3, 64, 64), -1e4)
    logits[0, 0, 10, 20] = 0.0  # row 10, column 20
    points = IntegralDecoder()(logits)[0, 0].numpy()
    np.testing.assert_allclose(points, [cell_to_pixel(20), cell_to_pixel(10)], atol=1e-3)
    assert points[0] == pytest.approx(4 * 20 + 1.5, abs=1e-3)


def test_argmax_is_quantised_to_cell_centres() -> None:
    rng = np.random.default_rng(3)
    truth = rng.uniform(2.0, 253.0, size=(50, 3, 2)).astype(np.float32)
    logits = torch.cat([gaussian_logits(t, sigma_cells=1.0) for t in truth])
    points = ArgmaxDecoder()(logits).numpy()
    # Every decoded coordinate is 4u + 1.5 for a whole cell u …
    cells = (points - 1.5) / 4.0
    np.testing.assert_allclose(cells, np.round(cells), atol=1e-5)
    # … the nearest one to the truth, so the quantisation error is at most half a cell (2 px).
    np.testing.assert_allclose(points, cell_to_pixel(np.round(pixel_to_cell(truth))), atol=1e-4)
    assert np.abs(points - truth).max() <= 2.0 + 1e-4
    assert np.abs(points - truth).mean() > 0.5  # a real quantisation error, unlike soft-argmax


def test_quarter_offset_moves_the_argmax_a_quarter_cell_towards_the_higher_neighbour() -> None:
    logits = torch.zeros(2, 1, 64, 64)
    logits[0, 0, 10, 20], logits[0, 0, 10, 21], logits[0, 0, 9, 20] = 1.0, 0.5, 0.3  # right and up higher
    logits[1, 0, 0, 63] = 1.0  # a corner cell has one neighbour per axis: no refinement
    refined = ArgmaxDecoder(quarter_offset=True)(logits).numpy()
    np.testing.assert_allclose(refined[0, 0], [cell_to_pixel(20) + 1.0, cell_to_pixel(10) - 1.0])
    np.testing.assert_allclose(refined[1, 0], ArgmaxDecoder()(logits).numpy()[1, 0])
    assert isinstance(PoseResNet().decode, ArgmaxDecoder) and PoseResNet().decode.quarter_offset


def test_blazepose_regression_branch_does_not_reach_the_heatmap_branch() -> None:
    torch.manual_seed(0)
    net = BlazePose().train()
    net(torch.randn(2, 3, 64, 64)).sum().backward()
    assert all(p.grad is None for m in net.heatmap_branch() for p in m.parameters())
    assert all(p.grad is not None for m in net.regression_branch() for p in m.parameters())
