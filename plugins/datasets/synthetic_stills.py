"""`dataset=synthetic_stills`: the embedded default — rendered wheel–rail stills with exact points."""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cached_property
from typing import Iterator

from benchbench.core.contracts import Dataset, PluginConfig, Sample
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, between, found, one_of, positive_range
from benchbench.data.synthetic.geometry import WHEEL_POINTS
from benchbench.data.synthetic.stills import SPLITS, StillsSpec, stills_split
from benchbench.data.synthetic.swing import SWING_CAMERAS, SwingMotion, generate_swing, swing_folder
from benchbench_plugins.datasets.labelme import LabelMeStills


class SyntheticStills(Dataset):
    """256×256 RoI crops (kind=crop) or 1920×1080 full frames (kind=full) of generated scenes.

    Generated once per parameter set and split into <cache>/synthetic/stills-<hash>/<split>/ in the
    paper's LabelMe layout (only the split a run reads; with a run's limit=N, only the scenes of its first
    N images, in <split>-first<scenes>/), then read like any user's LabelMe folder.
    """

    @dataclass
    class Config(PluginConfig, StillsSpec):
        """The generation parameters of StillsSpec (one place for their defaults), plus how to read them."""

        split: str = "test"
        """train, val or test."""
        kind: str = "crop"
        """crop: 256×256 RoI crops; full: full frames with their RoI box in meta.roi_box."""
        cache_dir: str = ""
        """Empty: $BENCHBENCH_CACHE, else ~/.cache/benchbench."""
        workers: int = 0
        """Processes used to generate (0: one per core)."""
        swing_shifts: int = 0
        """0: the stills. N ≥ 2: swing sets instead: every scene of the split rendered at N wheel
        positions evenly over its play, everything else fixed, in one RoI box per scene; the
        images of one scene share meta.group, within which disp_gain is measured."""
        swing_camera: str = "rail"
        """Swing sets only. rail: the camera stays put and the wheel moves in the picture. wheel: the
        camera rides with the wheel, as on a bogie frame and in the sequences, so the rail moves instead."""
        swing_track_mm: float = 0.0
        """Swing sets only: track travelled from one wheel position to the next (mm); 0 keeps the track bed
        still, more scrolls it under the wheel as in a running train."""

        def check(self) -> list[ConfigProblem]:
            """A known split, kind and wheel point, scenes to render, a positive scale range, swing sets of >= 2 crops."""
            swing = self.swing_shifts
            return [*super().check(), *found(
                one_of("split", self.split, SPLITS),
                one_of("kind", self.kind, ("crop", "full")),
                one_of("wheel_point", self.wheel_point, tuple(WHEEL_POINTS)),
                at_least("n_scenes", self.n_scenes, 1, integer=True),
                at_least("crops_per_scene", self.crops_per_scene, 1, integer=True),
                at_least("workers", self.workers, 0, integer=True),
                None if swing == 0 or swing >= 2 else ConfigProblem("swing_shifts", swing, "0 or an integer >= 2"),
                ConfigProblem("swing_shifts", swing, "0 with kind=full (swing sets are RoI crops)") if swing and self.kind == "full" else None,
                one_of("swing_camera", self.swing_camera, SWING_CAMERAS),
                at_least("swing_track_mm", self.swing_track_mm, 0.0),
                between("weeds_share", self.weeds_share, 0.0, 1.0),
            ), *positive_range("mm_per_px_min", self.mm_per_px_min, "mm_per_px_max", self.mm_per_px_max)]

    def __init__(self, config: "SyntheticStills.Config") -> None:
        super().__init__(config)
        self.spec = StillsSpec(**{f.name: getattr(config, f.name) for f in fields(StillsSpec)})
        self.cache = config.cache_dir or None
        self.motion = SwingMotion(config.swing_camera, float(config.swing_track_mm))
        self.root = (swing_folder(self.spec, config.split, config.swing_shifts, self.cache, self.motion) if config.swing_shifts
                     else self.spec.folder(self.cache, config.kind))
        self.first = 0

    def take(self, count: int) -> None:
        """Generate only the scenes that hold the split's first `count` images, unless the whole split is cached."""
        self.first = count

    @cached_property
    def _reader(self) -> LabelMeStills:
        """The split's LabelMe folder, generated at the first len() or iteration."""
        config = self.config
        folder = (
            generate_swing(self.spec, config.split, config.swing_shifts, self.cache, config.workers, first=self.first,
                           motion=self.motion)
            if config.swing_shifts
            else stills_split(self.spec, config.split, self.cache, config.workers, kind=config.kind, first=self.first)
        )
        reader_config = LabelMeStills.Config(
            name="labelme", root=str(folder), split=config.split, suffix="256" if config.kind == "crop" else "full",
        )
        return LabelMeStills(reader_config, check_images=False)

    def __len__(self) -> int:
        return len(self._reader)

    def __iter__(self) -> Iterator[Sample]:
        for sample in self._reader:
            sample.meta.source = f"synthetic_stills:{sample.meta.source}"
            yield sample

    def fingerprint(self) -> str:
        """Hash of the generation parameters and generator version, with the split and kind."""
        return f"{self.root.name}:{self.config.split}:{self.config.kind}"
