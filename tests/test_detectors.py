"""The CNN detector plugins: weights resolution, the one-line 'no weights' error, refusing foreign
checkpoints, and the shipped LightPointNet on real synthetic stills."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchbench.core.hashing import file_fingerprint
from benchbench.nn.checkpoints import CheckpointMeta, CheckpointMismatch, save_checkpoint
from benchbench.core.config import build_plugin
from benchbench.core.contracts import HasWeights, MissingWeights
from benchbench.core.registry import get_plugin_class
from benchbench.nn.lightpointnet import LightPointNet

SHIPPED = get_plugin_class("detector", "lightpointnet").shipped_weights


@pytest.fixture
def empty_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A cache without trained checkpoints, so only shipped weights can be found."""
    monkeypatch.setenv("BENCHBENCH_CACHE", str(tmp_path))
    return tmp_path


@pytest.mark.parametrize("name", ["poseresnet", "blazepose"])
def test_missing_weights_fail_with_one_line_saying_how_to_train(name: str, empty_cache: Path) -> None:
    with pytest.raises(MissingWeights) as caught:
        build_plugin("detector", {"name": name})
    message = str(caught.value)
    assert "\n" not in message
    assert f"python -m benchbench.train detector={name}" in message
    assert "auto_train=true" in message and "detector.weights=" in message
    assert " h " in message or " min " in message  # how long it takes here


def lpn_checkpoint(path: Path, input_shape: tuple[int, int, int] = (3, 256, 256)) -> Path:
    """An untrained LightPointNet checkpoint with real metadata."""
    meta = CheckpointMeta(plugin="lightpointnet", network_class="", input_shape=input_shape)
    return save_checkpoint(path, LightPointNet(), meta)


def test_weights_of_another_network_are_refused(tmp_path: Path) -> None:
    path = lpn_checkpoint(tmp_path / "lpn.pt")
    with pytest.raises(CheckpointMismatch, match="LightPointNet.*not the .*ReceptionNet"):
        build_plugin("detector", {"name": "receptionnet", "weights": str(path)})


def test_weights_of_another_input_shape_are_refused(tmp_path: Path) -> None:
    path = lpn_checkpoint(tmp_path / "lpn128.pt", (3, 128, 128))
    with pytest.raises(CheckpointMismatch, match=r"input \(3, 128, 128\), not \(3, 256, 256\)"):
        build_plugin("detector", {"name": "lightpointnet", "weights": str(path)})


def test_detector_weights_path_loads_any_checkpoint_with_its_card(tmp_path: Path) -> None:
    path = lpn_checkpoint(tmp_path / "lpn.pt")
    detector = build_plugin("detector", {"name": "lightpointnet", "weights": str(path)})
    card = detector.weights_card()
    assert isinstance(detector, HasWeights) and card.path == path
    assert detector.fingerprint() == card.fingerprint == file_fingerprint(path)
    assert card.plugin == "lightpointnet" and card.input_size == (256, 256)
    # a checkpoint that records no training: its training data and point definition are not known
    assert card.training_data == {} and card.wheel_point is None


needs_shipped = pytest.mark.skipif(not SHIPPED.is_file(), reason="no shipped LightPointNet weights yet")


@needs_shipped
def test_shipped_lightpointnet_is_the_default(empty_cache: Path) -> None:
    detector = build_plugin("detector", {"name": "lightpointnet"})
    card = detector.weights_card()
    assert card.path == SHIPPED
    assert detector.fingerprint() == card.fingerprint == file_fingerprint(SHIPPED)
    assert SHIPPED.stat().st_size < 20 * 2**20
    assert card.training_data["name"] == "synthetic_stills" and card.wheel_point == "flange_tip"
    np.testing.assert_allclose(np.array(card.normalisation), np.stack(detector.normalisation()), rtol=1e-6)


@needs_shipped
def test_shipped_lightpointnet_predicts_in_the_pixels_of_any_image_size() -> None:
    import cv2
    import torch

    image = next(iter(build_plugin("dataset", {"name": "synthetic_stills", "split": "val"}))).image
    detector = build_plugin("detector", {"name": "lightpointnet", "weights": str(SHIPPED)})
    points = detector.predict(image[None])
    assert points.shape == (1, 3, 2) and points.dtype == np.float32
    # The same scene at twice the resolution: points twice as far from the image's top-left edge.
    big = cv2.resize(image, (512, 512), interpolation=cv2.INTER_CUBIC)
    np.testing.assert_allclose(detector.predict(big[None]), (points + 0.5) * 2 - 0.5, atol=2.0)
    with torch.inference_mode():
        net_points = detector.network()(torch.from_numpy(detector.preprocess(image[None])))
    np.testing.assert_allclose(net_points.numpy(), points, atol=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lightpointnet", "receptionnet"])
def test_shipped_weights_find_the_points_on_synthetic_test_stills(name: str) -> None:
    from benchbench.metrics.bins import point_metrics

    shipped = get_plugin_class("detector", name).shipped_weights
    assert shipped.stat().st_size < 20 * 2**20
    data = build_plugin("dataset", {"name": "synthetic_stills", "split": "test"})
    samples = [s for _, s in zip(range(96), data)]
    detector = build_plugin("detector", {"name": name})
    assert detector.weights_card().path == shipped
    pred = detector.predict(np.stack([s.image for s in samples]))
    metrics = point_metrics(pred, np.stack([s.keypoints for s in samples]), 1.0)
    print({k: round(v, 3) for k, v in metrics.items() if k.startswith("bin_")})
    # The shipped weights' level (README: about 49% in 0–1 px and 0.3–0.4% misses on all 767 test
    # crops for both), far from an untrained network's (0% in 0–1 px, ~40% misses).
    assert metrics["bin_0_1.mean3"] > 0.40 and metrics["bin_gt_20.mean3"] < 0.02
