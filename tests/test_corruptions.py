"""Corruption plugins: contract, seeding, severity ordering, and what each one does to pixels."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Corruption, CorruptionConfig
from benchbench.core.registry import load_plugins
from benchbench.plots.scene_sketch import sketch_wheel_rail
from benchbench_plugins.corruptions.kernels import convolve, disk_kernel, line_kernel
from benchbench_plugins.corruptions.mixed import PHOTOMETRIC

GEOMETRIC = ("hflip", "rotation", "perspective", "random_crop")
SAME_SHAPE = ("none",) + PHOTOMETRIC + ("hflip", "rotation", "perspective")
RANDOM = ("gaussian_noise", "shot_noise", "impulse_noise", "motion_blur", "snow", "frost", "fog",
          "occlusion", "rotation", "perspective", "mixed")


@pytest.fixture(scope="module")
def scene() -> tuple[np.ndarray, np.ndarray]:
    return sketch_wheel_rail(256, seed=3)


def corruption(name: str) -> Corruption:
    return build_plugin("corruption", {"name": name})


def distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a.astype(np.float64) - b.astype(np.float64)).mean())


def test_every_planned_corruption_loads_with_a_config_and_the_right_kind():
    loaded = {p.ref.name: p for p in load_plugins("corruption")}
    for name in ("none", "mixed") + PHOTOMETRIC + GEOMETRIC:
        assert loaded[name].cls is not None, loaded[name].error
        assert issubclass(loaded[name].cls.Config, CorruptionConfig)
        assert loaded[name].cls.geometric == (name in GEOMETRIC), name


@pytest.mark.parametrize("name", SAME_SHAPE + ("mixed",))
def test_uint8_rgb_in_same_shape_out_and_seeded(name, scene):
    image, keypoints = scene
    plugin = corruption(name)
    first, _ = plugin(image, 3, np.random.default_rng([7, 0]), keypoints)
    again, _ = plugin(image, 3, np.random.default_rng([7, 0]), keypoints)
    assert first.dtype == np.uint8 and first.shape == image.shape
    np.testing.assert_array_equal(first, again)
    if name in RANDOM:
        other, _ = plugin(image, 3, np.random.default_rng([7, 1]), keypoints)
        assert not np.array_equal(first, other)


@pytest.mark.parametrize("name", ("none",) + PHOTOMETRIC)
def test_photometric_corruptions_keep_keypoints_and_input(name, scene):
    image, keypoints = scene
    before = image.copy()
    _, moved = corruption(name)(image, 5, np.random.default_rng(0), keypoints)
    assert moved is keypoints
    np.testing.assert_array_equal(image, before)


@pytest.mark.parametrize("name", PHOTOMETRIC + ("rotation", "perspective"))
def test_distance_from_clean_grows_with_severity(name, scene):
    image, keypoints = scene
    plugin = corruption(name)
    distances = [distance(plugin(image, s, np.random.default_rng(11), keypoints)[0], image) for s in range(1, 6)]
    assert distances[0] > 0.5, distances
    assert all(b > a for a, b in zip(distances, distances[1:])), distances


def test_flip_distance_does_not_depend_on_severity(scene):
    image, _ = scene
    distances = {distance(corruption("hflip")(image, s, np.random.default_rng(0))[0], image) for s in range(1, 6)}
    assert len(distances) == 1 and distances.pop() > 10


@pytest.mark.parametrize("name", PHOTOMETRIC + tuple(g for g in GEOMETRIC if g != "hflip"))
def test_severity_outside_the_table_is_refused(name, scene):
    with pytest.raises(ValueError, match="severity"):
        corruption(name)(scene[0], 6, np.random.default_rng(0), scene[1])


def test_non_uint8_rgb_input_is_refused(scene):
    with pytest.raises(ValueError, match="uint8"):
        corruption("fog")(scene[0].astype(np.float32), 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="H×W×3"):
        corruption("gaussian_noise")(scene[0][..., 0], 1, np.random.default_rng(0))


def test_gaussian_noise_has_the_configured_standard_deviation():
    grey = np.full((256, 256, 3), 128, np.uint8)
    for severity, sigma in enumerate(corruption("gaussian_noise").Config().sigma[:3], start=1):
        out, _ = corruption("gaussian_noise")(grey, severity, np.random.default_rng(severity))
        noise = out.astype(np.float64) - 128
        assert abs(noise.mean()) < 0.5
        assert noise.std() == pytest.approx(255 * sigma, rel=0.03)


def test_shot_noise_is_poisson_in_photon_counts():
    photons = corruption("shot_noise").Config().photons[2]
    grey = np.full((256, 256, 3), 102, np.uint8)
    out, _ = corruption("shot_noise")(grey, 3, np.random.default_rng(1))
    counts = out.astype(np.float64) * photons / 255
    rate = 102 * photons / 255
    assert counts.mean() == pytest.approx(rate, rel=0.02)
    assert counts.var() == pytest.approx(rate, rel=0.05)
    assert np.allclose(counts, np.round(counts), atol=0.03)


def test_impulse_noise_replaces_the_configured_share_with_salt_and_pepper():
    amount = corruption("impulse_noise").Config().amount[4]
    grey = np.full((256, 256, 3), 128, np.uint8)
    out, _ = corruption("impulse_noise")(grey, 5, np.random.default_rng(2))
    assert set(np.unique(out)) == {0, 128, 255}
    assert (out == 0).mean() == pytest.approx(amount / 2, rel=0.05)
    assert (out == 255).mean() == pytest.approx(amount / 2, rel=0.05)


def test_dft_convolution_matches_opencv_filter2d(scene):
    image = scene[0].astype(np.float32)
    for kernel in (disk_kernel(8.0), line_kernel(24.0, 33.0), line_kernel(20.0, -70.0, sigma=6.0)):
        assert kernel.size > 121
        expected = cv2.filter2D(image, cv2.CV_32F, kernel, borderType=cv2.BORDER_REFLECT_101)
        for reuse in (True, False, True):
            np.testing.assert_allclose(convolve(image, kernel, reuse), expected, atol=0.02)
        rounded = convolve(image.astype(np.uint8), kernel)
        assert rounded.dtype == np.uint8
        assert np.abs(rounded.astype(np.float32) - expected).max() <= 0.51


def test_kernels_are_normalised_and_the_disk_has_the_paper_area():
    for radius in (3.0, 6.5, 10.0):
        kernel = disk_kernel(radius)
        assert kernel.sum() == pytest.approx(1.0, abs=1e-5)
        assert (kernel > 0.5 * kernel.max()).sum() == pytest.approx(np.pi * radius**2, rel=0.12)
    line = line_kernel(16.0, 0.0)
    assert line.shape[0] <= 3 and line.sum() == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("name", ("defocus_blur", "motion_blur"))
def test_blur_does_not_move_a_point(name):
    dot = np.zeros((96, 96, 3), np.float32)
    cv2.circle(dot, (40 * 16 + 5, 51 * 16 + 11), 2 * 16, (255, 255, 255), -1, cv2.LINE_AA, shift=4)
    dot = dot.astype(np.uint8)
    out, _ = corruption(name)(dot, 5, np.random.default_rng(4))
    weights = out[..., 0].astype(np.float64)
    ys, xs = np.indices(weights.shape)
    before = dot[..., 0].astype(np.float64)
    for grid in (xs, ys):
        assert (weights * grid).sum() / weights.sum() == pytest.approx((before * grid).sum() / before.sum(), abs=0.5)


def test_brightness_and_darkness_move_lightness_only(scene):
    image = scene[0]
    lightness = cv2.cvtColor(image, cv2.COLOR_RGB2HLS)[..., 1].astype(np.float64)
    bright, _ = corruption("brightness")(image, 2, np.random.default_rng(0))
    dark, _ = corruption("darkness")(image, 2, np.random.default_rng(0))
    assert cv2.cvtColor(bright, cv2.COLOR_RGB2HLS)[..., 1].mean() == pytest.approx(min(255, lightness.mean() + 51), abs=4)
    assert cv2.cvtColor(dark, cv2.COLOR_RGB2HLS)[..., 1].mean() == pytest.approx(0.65 * lightness.mean(), abs=3)


def test_relighting_keeps_colours_natural(scene):
    """Brightness keeps chroma (no vivid noise in lifted shadows); darkness scales it like light."""
    image = scene[0]
    chroma = lambda x: (x.max(axis=2).astype(float) - x.min(axis=2)).mean()
    bright, _ = corruption("brightness")(image, 3, np.random.default_rng(0))
    dark, _ = corruption("darkness")(image, 3, np.random.default_rng(0))
    assert chroma(bright) == pytest.approx(chroma(image), rel=0.12)
    assert chroma(dark) == pytest.approx(0.5 * chroma(image), rel=0.12)


def test_weather_whitens_and_dirt_darkens(scene):
    image = scene[0]
    for name in ("fog", "frost", "snow"):
        out, _ = corruption(name)(image, 4, np.random.default_rng(5))
        assert out.mean() - image.mean() > 3, name
    bright = np.full((256, 256, 3), 190, np.uint8)
    dirty, _ = corruption("occlusion")(bright, 4, np.random.default_rng(5))
    assert bright.mean() - dirty.mean() > 3
    assert dirty.min() < 155


def test_corruptions_work_on_full_frames():
    frame = cv2.resize(sketch_wheel_rail(256, seed=1)[0], (1920, 1080))
    for name in ("fog", "frost", "snow", "occlusion", "defocus_blur"):
        out, _ = corruption(name)(frame, 3, np.random.default_rng(0))
        assert out.shape == frame.shape and out.dtype == np.uint8
        assert distance(out, frame) > 1, name
