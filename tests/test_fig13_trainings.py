"""Fig. 13 (a) against (b): the clean-trained LightPointNet variant, its training command and its place in the report."""

from __future__ import annotations

import shlex

from benchbench.core.config import build_plugin
from benchbench.data.augment import geometric_entries, paper_entries
from benchbench.training.detector import detector_config
from benchbench_plugins.detectors.lightpointnet import LightPointNetDetector
from benchbench_plugins.detectors.lightpointnet_clean import LightPointNetCleanDetector


def test_the_clean_variant_trains_with_the_geometric_steps_and_no_corruption() -> None:
    # any LightPointNet weights load: the command does not depend on them
    detector = build_plugin("detector", {"name": "lightpointnet_clean", "weights": str(LightPointNetDetector.shipped_weights)})
    words = shlex.split(detector.train_command())
    assert words[:3] == ["python", "-m", "benchbench.train"]
    config = detector_config(words[3:])
    assert config.detector.name == "lightpointnet_clean"
    assert config.augment.entries == geometric_entries()
    assert [e.name for e in paper_entries()] == [*(e.name for e in geometric_entries()), "mixed"]


def test_the_clean_variant_ships_weights_of_its_own() -> None:
    clean = build_plugin("detector", {"name": "lightpointnet_clean"})
    augmented = build_plugin("detector", {"name": "lightpointnet"})
    assert type(clean.network()) is type(augmented.network())
    assert clean.fingerprint() != augmented.fingerprint()
    assert clean.weights_card().path == LightPointNetCleanDetector.shipped_weights
