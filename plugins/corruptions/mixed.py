"""The paper's corrupted test set: one photometric corruption per image, chosen at random."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from benchbench.core.contracts import Corruption, CorruptionConfig
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import found

PHOTOMETRIC: tuple[str, ...] = (
    "gaussian_noise", "shot_noise", "impulse_noise", "defocus_blur", "motion_blur",
    "snow", "frost", "fog", "brightness", "darkness", "occlusion",
)
"""The corruptions of the paper's Fig. 6 that leave the keypoints where they are."""


class Mixed(Corruption):
    """Per image: one member drawn uniformly, at a severity drawn uniformly from severity_range.

    Members are corruption configs (a name, or a mapping with `name` and that plugin's fields),
    built through the registry, so any installed corruption can join the mix by config. The
    severity it is called at is the mix's strongest: with severity_range set it must be the
    range's top (3 for the paper's 1..3), and any other is refused rather than ignored;
    severity_range None puts every image at the severity it is called at.
    """

    @dataclass
    class Config(CorruptionConfig):
        members: list[Any] = field(default_factory=lambda: list(PHOTOMETRIC))
        severity_range: list[int] | None = field(default_factory=lambda: [1, 3])
        """Inclusive [low, high] the severity is drawn from (paper: 1..3)."""

        def check(self) -> list[ConfigProblem]:
            """A severity range within 1..5, low first, whose top is the severity."""
            bounds = self.severity_range
            ok = bounds is None or (len(bounds) == 2 and 1 <= bounds[0] <= bounds[1] <= 5)
            expected = "[low, high] with 1 <= low <= high <= 5"
            problems = [*super().check(), *found(None if ok else ConfigProblem("severity_range", bounds, expected))]
            if ok and bounds is not None and self.severity != bounds[1]:
                problems.append(ConfigProblem("severity", self.severity, severity_expected(bounds)))
            return problems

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
        bounds = self.config.severity_range
        if bounds is not None and severity != bounds[1]:
            raise ValueError(f"mixed called at severity {severity}: expected {severity_expected(bounds)}")
        member = self.members[int(rng.integers(len(self.members)))]
        if bounds is not None:
            low, high = bounds
            severity = int(rng.integers(low, high + 1))
        return member(image, severity, rng, keypoints)


def severity_expected(bounds: list[int]) -> str:
    """What mixed expects of the severity it is called at, for a severity range."""
    return (f"{bounds[1]}, the top of severity_range {list(bounds)} that each image's severity is drawn from "
            "(severity_range=null: every image at the severity)")
