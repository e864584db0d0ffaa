"""The paper's corrupted test set: one photometric corruption per image, chosen at random."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from benchbench.core.contracts import Corruption, CorruptionConfig
from benchbench.core.ranges import ConfigProblem, found

PHOTOMETRIC: tuple[str, ...] = (
    "gaussian_noise", "shot_noise", "impulse_noise", "defocus_blur", "motion_blur",
    "snow", "frost", "fog", "brightness", "darkness", "occlusion",
)
"""The corruptions of the paper's Fig. 6 that leave the keypoints where they are."""


class Mixed(Corruption):
    """Per image: one member drawn uniformly, at a severity drawn uniformly from severity_range.

    Members are corruption configs (a name, or a mapping with `name` and that plugin's fields),
    built through the registry, so any installed corruption can join the mix by config. With
    severity_range set the severity passed in is ignored; severity_range None uses it instead.
    """

    @dataclass
    class Config(CorruptionConfig):
        members: list[Any] = field(default_factory=lambda: list(PHOTOMETRIC))
        severity_range: list[int] | None = field(default_factory=lambda: [1, 3])
        """Inclusive [low, high] the severity is drawn from (paper: 1..3)."""

        def check(self) -> list[ConfigProblem]:
            """A severity range within 1..5, low first."""
            bounds = self.severity_range
            ok = bounds is None or (len(bounds) == 2 and 1 <= bounds[0] <= bounds[1] <= 5)
            expected = "[low, high] with 1 <= low <= high <= 5"
            return [*super().check(), *found(None if ok else ConfigProblem("severity_range", bounds, expected))]

    def __init__(self, config: Config) -> None:
        from benchbench.core.config import build_plugin

        super().__init__(config)
        if not config.members:
            raise ValueError("mixed needs at least one member corruption")
        self.members: list[Corruption] = [
            build_plugin("corruption", {"name": m} if isinstance(m, str) else dict(m)) for m in config.members
        ]
        self.geometric = any(member.geometric for member in self.members)

    def __call__(
        self,
        image: np.ndarray,
        severity: int,
        rng: np.random.Generator,
        keypoints: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The image through one randomly chosen member at a random severity."""
        member = self.members[int(rng.integers(len(self.members)))]
        if self.config.severity_range is not None:
            low, high = self.config.severity_range
            severity = int(rng.integers(low, high + 1))
        return member(image, severity, rng, keypoints)
