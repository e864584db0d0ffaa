"""The motion term of training (benchbench.training.swing): pairs of one swing set, the error of D's
change, and the detector trainer that adds it to its loss."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from benchbench.data.augment import AugmentConfig, AugmentEntry, Augmenter
from benchbench.nn.checkpoints import checkpoint_meta, read_checkpoint
from benchbench.training.detector import detector_config, train
from benchbench.training.swing import SwingSets, d_change_error, load_swing, pair_crops, pair_index


def planted_pairs(seed: int, pairs: int) -> torch.Tensor:
    """True points (2·pairs, 3, 2): firsts, then partners whose wheel point moved by up to ±6 px."""
    rng = np.random.default_rng(seed)
    first = rng.uniform(60, 200, (pairs, 3, 2))
    second = first.copy()
    second[:, 0, 0] += rng.uniform(-6, 6, pairs)
    return torch.from_numpy(np.concatenate([first, second]).astype(np.float32))


def test_d_change_error_is_what_a_gain_below_one_loses_and_ignores_a_steady_offset() -> None:
    truth = planted_pairs(seed=1, pairs=32)
    change = (truth[32:, 0, 0] - truth[:32, 0, 0]).abs().mean()
    # a network that follows 80% of the wheel's motion around the first crop's place
    shrunk = truth.clone()
    shrunk[32:, 0, 0] = truth[:32, 0, 0] + 0.8 * (truth[32:, 0, 0] - truth[:32, 0, 0])
    assert float(d_change_error(shrunk, truth)) == pytest.approx(0.2 * float(change), rel=1e-5)
    # the same P_w offset in both crops of a pair, or all points moved together, costs nothing
    offset = truth.clone()
    offset[:, 0, 0] += 3.0
    offset[:, :, 1] -= 5.0
    assert float(d_change_error(offset, truth)) == pytest.approx(0.0, abs=1e-5)
    assert float(d_change_error(truth, truth)) == 0.0


def test_pairs_are_two_different_crops_of_one_swing_set() -> None:
    sets = np.repeat(np.arange(5), 3)
    swing = SwingSets(np.zeros((15, 4, 4, 3), np.uint8), np.zeros((15, 3, 2), np.float32), sets, "f")
    index = pair_index(swing, 200, np.random.default_rng(0))
    first, second = index[:200], index[200:]
    assert len(index) == 400
    assert np.all(sets[first] == sets[second]) and np.all(first != second)
    assert set(first) == set(range(15))
    np.testing.assert_array_equal(index, pair_index(swing, 200, np.random.default_rng(0)))


def test_augmented_pair_crops_move_their_truth_with_them() -> None:
    rng = np.random.default_rng(3)
    images = rng.integers(0, 255, (4, 32, 32, 3), dtype=np.uint8)
    points = rng.uniform(4, 28, (4, 3, 2)).astype(np.float32)
    swing = SwingSets(images, points, np.array([0, 0, 1, 1]), "f")
    index = np.array([0, 2, 1, 3])
    plain_images, plain_points = pair_crops(swing, index, None, rng)
    np.testing.assert_array_equal(plain_images, images[index])
    flip = Augmenter.from_config(AugmentConfig([AugmentEntry("hflip", p=1.0, severity=[1])]))
    flipped_images, flipped_points = pair_crops(swing, index, flip, rng)
    np.testing.assert_array_equal(flipped_images, images[index][:, :, ::-1])
    # mirrored: y unchanged, x mirrored about the crop's centre line, so D's change keeps its size
    np.testing.assert_allclose(flipped_points[..., 1], points[index][..., 1])
    np.testing.assert_allclose(flipped_points[..., 0] + points[index][..., 0], np.full((4, 3), flipped_points[0, 0, 0] + points[0, 0, 0]))
    np.testing.assert_array_equal(plain_points, points[index])


def test_detector_training_adds_the_motion_term_of_the_training_splits_swing_sets(tmp_path: Path) -> None:
    data = {"name": "synthetic_stills", "n_scenes": 4, "cache_dir": str(tmp_path / "data")}
    swing = load_swing(data, "train", 2)
    assert len(np.unique(swing.sets)) * 2 == len(swing.sets)
    overrides = ["detector=lightpointnet", "profile=quick", "profile.max_steps=3", "profile.batch_size=2", "profile.epochs=1",
                 "augment.entries=[]", "dataset.n_scenes=4", f"dataset.cache_dir={tmp_path / 'data'}", "workers=0",
                 "swing_shifts=2", "swing_pairs=2"]
    with_motion = train(detector_config([*overrides, f"out={tmp_path / 'motion'}"]))
    without = train(detector_config([*overrides[:-2], f"out={tmp_path / 'plain'}"]))
    meta, plain = (checkpoint_meta(read_checkpoint(path)) for path in (with_motion, without))
    assert meta.train["config"]["swing_shifts"] == 2
    # the swing sets are part of the training data
    assert meta.data_fingerprint != plain.data_fingerprint


def test_the_motion_term_is_refused_for_a_detector_whose_points_have_no_gradient(tmp_path: Path) -> None:
    config = detector_config(["detector=poseresnet", "profile=quick", "swing_shifts=2", f"out={tmp_path}"])
    with pytest.raises(SystemExit, match=r"swing_shifts=2: .*'poseresnet' trains by 'heatmap'"):
        train(config)
