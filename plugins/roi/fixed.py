"""RoI given by configuration: one box for every frame (or the sequence's own, from its meta.json)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

from benchbench.core.contracts import Box, RoiConfig, RoiLocator, Sample
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import is_number


class FixedRoI(RoiLocator):
    """Always the configured box; where a sequence's meta gives its RoI (meta.roi_box) and use_meta is on, that one."""

    @dataclass
    class Config(RoiConfig):
        box: list[int] = field(default_factory=lambda: [832, 562, 256, 256])
        """(x, y, w, h) in full-frame pixels; the default is the bottom centre quarter of a 1920×1080 frame."""
        use_meta: bool = True
        """Take the box from the first calibration frame's meta.roi_box when it has one."""

        def check(self) -> list[ConfigProblem]:
            """A box [x, y, w, h] of integers, x and y at least 0, w and h at least 1."""
            box = list(self.box)
            ok = (len(box) == 4 and all(is_number(v) and v == int(v) for v in box) and min(box[:2]) >= 0
                  and min(box[2:]) >= 1)
            return [*super().check(), *([] if ok else [ConfigProblem("box", box, "[x, y, w, h], integers, x, y >= 0, w, h >= 1")])]

    def __init__(self, config: "FixedRoI.Config") -> None:
        super().__init__(config)
        if len(config.box) != 4 or config.box[2] <= 0 or config.box[3] <= 0:
            raise ValueError(f"fixed RoI: box must be (x, y, w, h) with w, h > 0, got {config.box}")
        self.current: Box = tuple(int(v) for v in config.box)  # type: ignore[assignment]

    def calibrate(self, samples: Sequence[Sample]) -> None:
        """Take the sequence's own RoI from its meta where allowed, else the configured box."""
        meta_box = samples[0].meta.roi_box if samples else None
        chosen = meta_box if (self.config.use_meta and meta_box is not None) else self.config.box
        self.current = tuple(int(v) for v in chosen)  # type: ignore[assignment]

    def box(self, sample: Sample) -> Box:
        """The box of the current sequence."""
        return self.current
