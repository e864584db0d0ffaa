"""`dataset=synthetic_sequences`: the six rendered sequences of Tab. 4's conditions, with ground truth per frame."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

from benchbench.core.camera import FPS
from benchbench.core.contracts import Dataset, PluginConfig, Sample
from benchbench.data.sequence_layout import scan_sequences, sequence_samples
from benchbench.data.synthetic.sequence_gen import generate_sequence, sequences_root
from benchbench.data.synthetic.geometry import DEFAULT_WHEEL_POINT, WHEEL_POINTS
from benchbench.data.synthetic.sequences import SEQUENCES, SequencesSpec
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, found, one_of, positive, positive_range
from benchbench_plugins.datasets.labelled_sequences import sequence_problems


class SyntheticSequences(Dataset):
    """Lithuania_forward_straight, Lithuania_backward_straight, Italy_curve, Italy_switch, Italy_straight,
    Italy2_highspeed: rendered once into <cache>/synthetic/sequences-<hash>/<name>/, then read back."""

    @dataclass
    class Config(PluginConfig):
        sequence: str = "all"
        """One of the six names, or all."""
        length_scale: float = 0.1
        """Frames = the paper's frame count × this (1.0: full lengths)."""
        frames_limit: int = 0
        """Render and read only the first N frames of each sequence (0: all)."""
        kind: str = "full"
        """full: 1920×1080 frames with meta.roi_box; crop: the 256×256 RoI, keypoints in crop pixels."""
        fps: float = FPS
        seed: int = 0
        mm_per_px_min: float = 0.6
        mm_per_px_max: float = 1.0
        format: str = "video"
        """video (mp4v) or png frames."""
        cache_dir: str = ""
        """Empty: $BENCHBENCH_CACHE, else ~/.cache/benchbench."""
        workers: int = 0
        """Processes used to render (0: one per core)."""
        wheel_point: str = DEFAULT_WHEEL_POINT
        """Where P_w lies on the wheel: flange_tip (the paper's point) or inner_face (the corner of the
        inner face and the flange); the frames are the same, the labels and D follow the point."""

        def check(self) -> list[ConfigProblem]:
            """A known kind, positive lengths, frame rate and scales (min <= max), workers >= 0."""
            return [*super().check(), *sequence_problems(self.kind, self.frames_limit), *found(
                one_of("sequence", self.sequence, ("all", "", *SEQUENCES)),
                one_of("wheel_point", self.wheel_point, tuple(WHEEL_POINTS)),
                positive("length_scale", self.length_scale),
                positive("fps", self.fps),
                at_least("workers", self.workers, 0, integer=True),
            ), *positive_range("mm_per_px_min", self.mm_per_px_min, "mm_per_px_max", self.mm_per_px_max)]

    def __init__(self, config: "SyntheticSequences.Config") -> None:
        super().__init__(config)
        names = list(SEQUENCES) if config.sequence in ("all", "") else [config.sequence]
        self.spec = SequencesSpec(
            names=names, length_scale=config.length_scale, frames_limit=config.frames_limit, fps=config.fps,
            seed=config.seed, mm_per_px_min=config.mm_per_px_min, mm_per_px_max=config.mm_per_px_max,
            format=config.format, wheel_point=config.wheel_point,
        )
        cache = config.cache_dir or None
        for name in names:
            generate_sequence(self.spec, name, cache, config.workers)
        root = sequences_root(self.spec, cache)
        self.records = [r for name in names for r in scan_sequences(root, name)]

    def __len__(self) -> int:
        return sum(len(r) for r in self.records)

    def __iter__(self) -> Iterator[Sample]:
        for record in self.records:
            for sample in sequence_samples(record, self.config.kind, source=f"synthetic_sequences:{record.name}"):
                yield sample

    def fingerprint(self) -> str:
        """Hash of the generation parameters and generator version, with the sequences and kind."""
        root = sequences_root(self.spec, self.config.cache_dir or None)
        return f"{root.name}:{'+'.join(self.spec.names)}:{self.config.kind}"
