"""Error bins and statistics against hand-computed cases, including values exactly on the edges."""

import math

import numpy as np
import pytest

from benchbench.metrics.bins import BIN_EDGES, bin_shares, point_metrics, x_errors


def points(xs: list[tuple[float, float, float]]) -> np.ndarray:
    """(N, 3, 2) points with the given x per point and y = 100."""
    arr = np.full((len(xs), 3, 2), 100.0)
    arr[:, :, 0] = np.asarray(xs)
    return arr


def test_edges_are_the_authors():
    assert BIN_EDGES == (1.5, 5.5, 20.5)


@pytest.mark.parametrize(
    "error, expected",
    [
        (0.0, "bin_0_1"),
        (1.49, "bin_0_1"),
        (1.5, "bin_1_5"),   # exactly on the edge: rounds to 2 px
        (5.49, "bin_1_5"),
        (5.5, "bin_5_20"),
        (20.49, "bin_5_20"),
        (20.5, "bin_gt_20"),
        (300.0, "bin_gt_20"),
        (math.inf, "bin_gt_20"),
    ],
)
def test_value_lands_in_its_bin(error, expected):
    shares = bin_shares(np.array([error]))
    assert shares[expected] == 1.0
    assert sum(shares.values()) == 1.0


def test_only_x_is_scored_and_nan_is_a_miss():
    gt = points([(10, 20, 30), (10, 20, 30)])
    pred = gt.copy()
    pred[:, :, 1] += 50.0  # y error does not count
    pred[1, 0, 0] = np.nan
    err = x_errors(pred, gt)
    assert err[0].tolist() == [0, 0, 0]
    assert math.isinf(err[1, 0])


def test_point_metrics_hand_computed():
    gt = points([(100, 100, 100)] * 4)
    # P_w errors 0, 2, 6, 25 -> one per bin; P_r1 errors 1.5, 1.5, 0, 0; P_r2 all 0
    pred = points([(100, 101.5, 100), (102, 98.5, 100), (106, 100, 100), (75, 100, 100)])
    m = point_metrics(pred, gt, mm_per_px=0.5)
    assert [m[f"{b}.P_w"] for b in ("bin_0_1", "bin_1_5", "bin_5_20", "bin_gt_20")] == [0.25] * 4
    assert m["bin_0_1.P_r1"] == 0.5 and m["bin_1_5.P_r1"] == 0.5
    assert m["bin_0_1.P_r2"] == 1.0
    # mean3 pools the 12 errors: 0-1 px: 1 + 2 + 4 = 7 of 12
    assert m["bin_0_1.mean3"] == pytest.approx(7 / 12)
    assert m["err_px_mean.P_w"] == pytest.approx((0 + 2 + 6 + 25) / 4)
    assert m["err_px_median.P_w"] == pytest.approx(4.0)
    assert m["err_mm_mean.P_w"] == pytest.approx(33 / 4 * 0.5)
    assert m["n_samples"] == 4


def test_shapes_are_checked():
    with pytest.raises(ValueError, match=r"\(N, 3, 2\)"):
        x_errors(np.zeros((2, 3)), np.zeros((2, 3)))
