"""Training augmentation from the corruption plugins: an ordered list of (corruption, probability,
severity) entries, so "trained clean" and "trained augmented" differ only in config.

    augmenter = Augmenter(PaperAugmentation().entries)      # or Augmenter.from_config(cfg.augment)
    image, keypoints = augmenter.apply(image, keypoints, rng)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

import numpy as np
from omegaconf import DictConfig, OmegaConf

from benchbench.core.config import build_plugin, command_line_text
from benchbench.core.contracts import Corruption


@dataclass
class AugmentEntry:
    """One step: apply corruption `name` with probability `p` at a severity drawn from `severity`."""

    name: str = "none"
    p: float = 1.0
    severity: list[int] = field(default_factory=lambda: [1, 3])
    """[s] for a fixed severity, [low, high] for one drawn uniformly from low..high. Given as a
    plain number s it means [s]; 0 means the default [1, 3]."""
    params: dict[str, Any] = field(default_factory=dict)
    """Fields of the corruption's own Config to override (e.g. {max_deg: [1, 2, 3, 4, 5]})."""

    def override(self) -> str:
        """The entry as one element of a command line's `augment.entries=[...]`."""
        return (f"{{name:{self.name},p:{command_line_text(self.p)},severity:{command_line_text(self.severity)},"
                f"params:{command_line_text(self.params)}}}")


@dataclass
class AugmentConfig:
    """An augmentation pipeline: entries applied in order. Empty: train on clean images."""

    entries: list[AugmentEntry] = field(default_factory=list)


def geometric_entries() -> list[AugmentEntry]:
    """The geometric steps of the paper's augmentation (Sect. 3.4): RoI crops at varied positions, flips,
    rotation and perspective for camera placement; training with these alone is Fig. 13 (a)'s clean training."""
    return [
        # Crops of 256×256 inputs are shifted with black padding; full frames are cropped inside.
        AugmentEntry("random_crop", p=1.0, severity=[1, 5], params={"stay_inside_image": False}),
        AugmentEntry("hflip", p=0.5, severity=[1]),
        AugmentEntry("rotation", p=0.5, severity=[1, 5]),
        AugmentEntry("perspective", p=0.5, severity=[1, 5]),
    ]


def paper_entries() -> list[AugmentEntry]:
    """The paper's augmented training (Sect. 3.4, 4.7): the geometric steps, then, for half the images, one
    photometric corruption of Fig. 6 at severity 1..3 (the `mixed` corruption)."""
    return [*geometric_entries(), AugmentEntry("mixed", p=0.5, severity=[3], params={"severity_range": [1, 3]})]


@dataclass
class PaperAugmentation(AugmentConfig):
    """AugmentConfig holding paper_entries() by default."""

    entries: list[AugmentEntry] = field(default_factory=paper_entries)


def as_entry(entry: AugmentEntry | Mapping[str, Any] | DictConfig) -> AugmentEntry:
    """An AugmentEntry from itself, a dict or a Hydra node, validated against the schema."""
    if isinstance(entry, AugmentEntry):
        return entry
    fields = dict(OmegaConf.to_container(entry) if isinstance(entry, DictConfig) else entry)
    if isinstance(fields.get("severity"), int):
        fields["severity"] = [fields["severity"]] if fields["severity"] else [1, 3]
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(AugmentEntry), fields))


class Augmenter:
    """Applies entries in order, each with its probability, to one training sample at a time."""

    def __init__(self, entries: Iterable[AugmentEntry | Mapping[str, Any] | DictConfig]) -> None:
        self.entries = [as_entry(e) for e in entries]
        for entry in self.entries:
            if not 0.0 <= entry.p <= 1.0:
                raise ValueError(f"augmentation {entry.name!r}: p must be in [0, 1], got {entry.p}")
            if len(entry.severity) not in (1, 2) or min(entry.severity) < 1:
                raise ValueError(f"augmentation {entry.name!r}: severity must be [s] or [low, high], got {entry.severity}")
        self.corruptions: list[Corruption] = [
            build_plugin("corruption", {**e.params, "name": e.name}) for e in self.entries
        ]

    @classmethod
    def from_config(cls, config: AugmentConfig | DictConfig | Mapping[str, Any]) -> "Augmenter":
        """An Augmenter for an AugmentConfig (or its dict / Hydra node)."""
        entries = config.entries if isinstance(config, AugmentConfig) else config["entries"]
        return cls(entries)

    def apply(
        self, image: np.ndarray, keypoints: np.ndarray | None, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The augmented image and its keypoints (moved by the geometric entries)."""
        for entry, corruption in zip(self.entries, self.corruptions):
            # Both draws always happen, so one entry's probability does not shift the others' randomness.
            chance = rng.random()
            low, high = entry.severity[0], entry.severity[-1]
            severity = int(rng.integers(low, high + 1))
            if chance < entry.p:
                image, keypoints = corruption(image, severity, rng, keypoints)
        return image, keypoints

    def __repr__(self) -> str:
        steps = ", ".join(f"{e.name}(p={e.p}, severity={e.severity})" for e in self.entries)
        return f"Augmenter([{steps}])"
