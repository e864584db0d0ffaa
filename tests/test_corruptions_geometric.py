"""Geometric corruptions and augmentation: the keypoints move exactly with the pixels."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from benchbench.data.augment import AugmentEntry, Augmenter, PaperAugmentation
from benchbench.core.config import build_plugin
from benchbench.core.contracts import Corruption
from benchbench.core.problems import ConfigError
from benchbench.core.registry import UnknownPluginError
from benchbench.plots.scene_sketch import sketch_wheel_rail
from benchbench_plugins.corruptions.mixed import PHOTOMETRIC


def dots(shape: tuple[int, int], keypoints: np.ndarray, sigma: float = 1.6) -> np.ndarray:
    """An image with one Gaussian dot per keypoint, P_w in red, P_r1 in green, P_r2 in blue."""
    ys, xs = np.indices(shape, dtype=np.float64)
    image = np.zeros(shape + (3,), np.float64)
    for channel, (x, y) in enumerate(keypoints):
        image[..., channel] = 255 * np.exp(-((xs - x) ** 2 + (ys - y) ** 2) / (2 * sigma**2))
    return np.rint(image).astype(np.uint8)


def dot_centres(image: np.ndarray, near: np.ndarray, window: int = 8) -> np.ndarray:
    """Intensity centroid of each channel's dot in a window around where it should be."""
    centres = []
    for channel, (x, y) in enumerate(near):
        x0, y0 = int(round(x)) - window, int(round(y)) - window
        patch = image[max(y0, 0) : y0 + 2 * window + 1, max(x0, 0) : x0 + 2 * window + 1, channel].astype(np.float64)
        ys, xs = np.indices(patch.shape)
        centres.append([(patch * xs).sum() / patch.sum() + max(x0, 0), (patch * ys).sum() / patch.sum() + max(y0, 0)])
    return np.array(centres)


KEYPOINTS = np.array([[101.3, 97.6], [118.8, 120.2], [171.4, 119.7]], np.float32)


@pytest.mark.parametrize("name", ["hflip", "rotation", "perspective"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_dot_at_each_keypoint_ends_up_under_its_moved_keypoint(name, seed):
    image = dots((256, 256), KEYPOINTS)
    out, moved = build_plugin("corruption", {"name": name})(image, 5, np.random.default_rng(seed), KEYPOINTS)
    assert moved.dtype == np.float32 and moved.shape == (3, 2)
    assert np.abs(moved - KEYPOINTS).max() > 1.0
    np.testing.assert_allclose(dot_centres(out, moved), moved, atol=0.5)


@pytest.mark.parametrize("seed", range(5))
def test_random_crop_from_a_full_frame_moves_keypoints_and_keeps_them_inside(seed):
    rng = np.random.default_rng(seed)
    frame_points = (KEYPOINTS + rng.uniform([0, 0], [1600, 800])).astype(np.float32)
    frame = dots((1080, 1920), frame_points)
    crop = build_plugin("corruption", {"name": "random_crop"})
    out, moved = crop(frame, 5, np.random.default_rng(seed), frame_points)
    assert out.shape == (256, 256, 3)
    assert np.all(moved >= 8) and np.all(moved <= 255 - 8)
    np.testing.assert_allclose(dot_centres(out, moved), moved, atol=0.5)
    offset = frame_points - moved
    np.testing.assert_array_equal(offset, np.round(offset))


def test_random_crop_keeps_keypoints_inside_even_at_the_frame_edge():
    crop = build_plugin("corruption", {"name": "random_crop", "margin": 12})
    points = np.array([[5.0, 1070.0], [20.0, 1060.0], [60.0, 1075.0]], np.float32)
    frame = np.zeros((1080, 1920, 3), np.uint8)
    for seed in range(20):
        _, moved = crop(frame, 5, np.random.default_rng(seed), points)
        assert np.all(moved[:, 0] >= 12) and np.all(moved <= 255 - 12), moved


def test_random_crop_shift_grows_with_severity():
    crop = build_plugin("corruption", {"name": "random_crop"})
    frame = np.zeros((1080, 1920, 3), np.uint8)
    points = KEYPOINTS + 700
    centred = points.mean(axis=0) - points.mean(axis=0)
    shifts = []
    for severity in range(1, 6):
        _, moved = crop(frame, severity, np.random.default_rng(3), points)
        shifts.append(float(np.abs((moved.min(0) + moved.max(0)) / 2 - 127.5 - centred).max()))
    assert all(b > a for a, b in zip(shifts, shifts[1:])), shifts


def test_random_crop_of_a_crop_sized_image_pads_where_asked():
    image = np.full((256, 256, 3), 200, np.uint8)
    inside = build_plugin("corruption", {"name": "random_crop"})
    padded = build_plugin("corruption", {"name": "random_crop", "stay_inside_image": False})
    same, kept = inside(image, 5, np.random.default_rng(1), KEYPOINTS)
    np.testing.assert_array_equal(same, image)
    np.testing.assert_array_equal(kept, KEYPOINTS)
    shifted, moved = padded(image, 5, np.random.default_rng(1), KEYPOINTS)
    assert (shifted == 0).any() and not np.array_equal(moved, KEYPOINTS)


def test_after_a_flip_p_r1_still_names_the_gauge_side_edge():
    image, keypoints = sketch_wheel_rail(256, seed=0, gauge_side="left")
    flipped, moved = build_plugin("corruption", {"name": "hflip"})(image, 1, np.random.default_rng(0), keypoints)
    mirrored_scene, mirrored_truth = sketch_wheel_rail(256, seed=0, gauge_side="right")
    np.testing.assert_array_equal(flipped, mirrored_scene)
    np.testing.assert_allclose(moved, mirrored_truth)
    for points in (keypoints, moved):
        assert abs(points[0, 0] - points[1, 0]) < abs(points[0, 0] - points[2, 0])


def test_warps_pull_back_keypoints_that_would_leave_the_image():
    near_edge = np.array([[3.0, 128.0], [250.0, 5.0], [128.0, 251.0]], np.float32)
    image = np.zeros((256, 256, 3), np.uint8)
    for name in ("rotation", "perspective"):
        for seed in range(10):
            _, moved = build_plugin("corruption", {"name": name, "margin": 2.0})(image, 5, np.random.default_rng(seed), near_edge)
            assert np.all(moved >= 2.0) and np.all(moved <= 253.0), (name, moved)


def test_keypoints_none_and_nan_rows_pass_through():
    image = dots((256, 256), KEYPOINTS)
    partial = KEYPOINTS.copy()
    partial[2] = np.nan
    for name in ("hflip", "rotation", "perspective", "random_crop"):
        plugin = build_plugin("corruption", {"name": name})
        _, none = plugin(image, 3, np.random.default_rng(0))
        assert none is None
        _, moved = plugin(image, 3, np.random.default_rng(0), partial)
        assert np.isnan(moved[2]).all() and np.isfinite(moved[:2]).all()


class Recorder(Corruption):
    """A real corruption that notes its name and severity, then hands over to the wrapped one."""

    def __init__(self, name: str, inner: Corruption, log: list) -> None:
        super().__init__(inner.config)
        self.name, self.inner, self.log = name, inner, log

    def __call__(self, image, severity, rng, keypoints=None):
        self.log.append((self.name, severity))
        return self.inner(image, severity, rng, keypoints)


def test_mixed_draws_one_member_per_image_at_a_severity_in_range():
    mixed = build_plugin("corruption", {"name": "mixed", "severity_range": [1, 3]})
    log: list = []
    mixed.members = [Recorder(n, m, log) for n, m in zip(mixed.config.members, mixed.members)]
    image = np.full((32, 32, 3), 128, np.uint8)
    for index in range(300):
        mixed(image, 3, np.random.default_rng([0, index]))
    assert len(log) == 300
    assert {name for name, _ in log} == set(PHOTOMETRIC)
    assert {severity for _, severity in log} == {1, 2, 3}
    fixed = build_plugin("corruption", {"name": "mixed", "severity_range": None, "members": ["fog"]})
    fixed.members = [Recorder("fog", fixed.members[0], log)]
    fixed(image, 5, np.random.default_rng(0))
    assert log[-1] == ("fog", 5)


def test_mixed_refuses_a_severity_it_would_ignore_at_the_config_and_at_the_call():
    with pytest.raises(ConfigError, match=r"^corruption\.severity=5: expected 3, the top of severity_range \[1, 3\]"):
        build_plugin("corruption", {"name": "mixed", "severity": 5})
    wide = build_plugin("corruption", {"name": "mixed", "severity": 5, "severity_range": [1, 5]})
    image = np.full((32, 32, 3), 128, np.uint8)
    with pytest.raises(ValueError, match=r"mixed called at severity 2: expected 5, the top of severity_range \[1, 5\]"):
        wide(image, 2, np.random.default_rng(0))
    # the augmentation's mixed step, called at its range's top, draws as the paper's 1..3
    [step] = [e for e in PaperAugmentation().entries if e.name == "mixed"]
    assert step.severity == [3] and step.params["severity_range"] == [1, 3]


def test_mixed_is_seeded_and_varies_per_image():
    mixed = build_plugin("corruption", {"name": "mixed"})
    image = sketch_wheel_rail(128, seed=2)[0]
    outs = [mixed(image, 3, np.random.default_rng([0, i]))[0] for i in range(6)]
    again = [mixed(image, 3, np.random.default_rng([0, i]))[0] for i in range(6)]
    for a, b in zip(outs, again):
        np.testing.assert_array_equal(a, b)
    assert len({o.tobytes() for o in outs}) == 6


def test_mixed_members_come_from_the_registry_with_their_own_config():
    mixed = build_plugin("corruption", {"name": "mixed", "members": ["hflip", {"name": "gaussian_noise", "sigma": [0, 0, 0, 0, 0]}]})
    assert mixed.geometric
    assert mixed.members[1].config.sigma == [0, 0, 0, 0, 0]
    with pytest.raises(UnknownPluginError, match="available"):
        build_plugin("corruption", {"name": "mixed", "members": ["no_such_corruption"]})


def test_augmenter_applies_entries_with_their_probabilities():
    image = np.full((64, 64, 3), 128, np.uint8)
    never = Augmenter([AugmentEntry("gaussian_noise", p=0.0)])
    always = Augmenter([{"name": "gaussian_noise", "p": 1.0, "severity": [5]}])
    half = Augmenter([AugmentEntry("gaussian_noise", p=0.5, severity=[1, 3])])
    rng = np.random.default_rng(0)
    assert all(np.array_equal(never.apply(image, None, rng)[0], image) for _ in range(20))
    assert not any(np.array_equal(always.apply(image, None, rng)[0], image) for _ in range(20))
    changed = sum(not np.array_equal(half.apply(image, None, rng)[0], image) for _ in range(200))
    assert 70 < changed < 130
    with pytest.raises(ValueError, match="p must be"):
        Augmenter([AugmentEntry("fog", p=1.5)])


def test_paper_augmentation_builds_from_hydra_and_moves_dots_with_keypoints():
    node = OmegaConf.structured(PaperAugmentation)
    augmenter = Augmenter.from_config(node)
    assert [e.name for e in augmenter.entries] == ["random_crop", "hflip", "rotation", "perspective", "mixed"]
    geometric_only = Augmenter([e for e in augmenter.entries if e.name != "mixed"])
    image = dots((256, 256), KEYPOINTS)
    for seed in range(6):
        rng = np.random.default_rng(seed)
        first = geometric_only.apply(image, KEYPOINTS, rng)
        out, moved = first
        np.testing.assert_allclose(dot_centres(out, moved), moved, atol=0.5)
        again = geometric_only.apply(image, KEYPOINTS, np.random.default_rng(seed))
        np.testing.assert_array_equal(again[0], out)
    full, _ = augmenter.apply(image, KEYPOINTS, np.random.default_rng(0))
    assert full.shape == (256, 256, 3) and full.dtype == np.uint8


def test_augment_entries_accept_a_plain_severity_number():
    augmenter = Augmenter([{"name": "fog", "p": 0.1, "severity": 0}, OmegaConf.create({"name": "snow", "severity": 4})])
    assert [e.severity for e in augmenter.entries] == [[1, 3], [4]]
    with pytest.raises(ValueError, match="severity"):
        Augmenter([{"name": "fog", "severity": [1, 2, 3]}])
