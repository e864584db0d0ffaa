"""The one weights resolver: which file a plugin loads, and the card of what that file is.

A learned detector, the patch refiner and the yolov3_tiny RoI each run weights from a file: the one
their config names, else the file the plugin ships, else the last result of their training command
in the cache. The card (benchbench.core.contracts.WeightsCard) is read from the file's checkpoint
metadata (benchbench.nn.checkpoints.CheckpointMeta), so that what the weights were trained on is
known without opening the checkpoint again.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from benchbench.core.config import option_defaults
from benchbench.core.contracts import MissingWeights, WeightsCard
from benchbench.core.hashing import file_fingerprint
from benchbench.nn.checkpoints import CheckpointMeta


def resolve_weights(configured: str, candidates: Sequence[Path | None], missing: str) -> Path:
    """The weights file to load: `configured` where set (a path, `~` expanded), else the first of `candidates` that
    exists; MissingWeights with the message `missing` where none does."""
    if configured:
        return Path(configured).expanduser()
    for candidate in candidates:
        if candidate is not None and candidate.is_file():
            return candidate
    raise MissingWeights(missing)


def weights_card(path: Path, meta: CheckpointMeta, normalisation: tuple[np.ndarray, np.ndarray] | None) -> WeightsCard:
    """The card of the weights file at `path` whose checkpoint metadata is `meta`, with the input normalisation the
    plugin applies."""
    dataset = training_dataset(meta)
    channels, height, width = meta.input_shape
    return WeightsCard(
        path=path,
        fingerprint=file_fingerprint(path),
        plugin=meta.plugin,
        input_size=(int(width), int(height)),
        normalisation=None if normalisation is None else (
            tuple(float(v) for v in normalisation[0]), tuple(float(v) for v in normalisation[1])),
        training_data=dataset,
        wheel_point=trained_wheel_point(dataset),
    )


def training_dataset(meta: CheckpointMeta) -> dict[str, Any]:
    """The config of the dataset the weights were trained on, as the training recorded it; {} where it did not."""
    config = meta.train.get("config", {}) if isinstance(meta.train, dict) else {}
    dataset = config.get("dataset", {}) if isinstance(config, dict) else {}
    return dict(dataset) if isinstance(dataset, dict) else {}


def trained_wheel_point(dataset: dict[str, Any]) -> str | None:
    """Where P_w lay on the wheel in a training dataset's config; None where its dataset has no such option."""
    if "wheel_point" in dataset:
        return str(dataset["wheel_point"])
    # trained before the option existed: at its default, where that dataset has the option
    return option_defaults("dataset", str(dataset.get("name", ""))).get("wheel_point")
