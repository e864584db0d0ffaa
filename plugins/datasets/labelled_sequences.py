"""`dataset=labelled_sequences`: sequences with per-frame ground truth (video or PNG frames + gt.csv + meta.json)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

from benchbench.core.contracts import Dataset, PluginConfig, Sample
from benchbench.core.hashing import Digest
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, found, one_of
from benchbench.data.sequence_layout import SequenceRecord, scan_sequences, sequence_samples

KINDS = ("full", "crop")


def sequence_problems(kind: str, frames_limit: int) -> list[ConfigProblem]:
    """What the sequence datasets share: a known kind, a frame limit >= 0."""
    return found(one_of("kind", kind, KINDS), at_least("frames_limit", frames_limit, 0, integer=True))


class LabelledSequences(Dataset):
    """Every sequence folder under root (or one), frames in order; see benchbench.data.sequence_layout."""

    @dataclass
    class Config(PluginConfig):
        root: str = ""
        """A folder of sequence folders, or one sequence folder."""
        sequence: str = "all"
        """One sequence (folder name) or all."""
        kind: str = "full"
        """full: whole frames with meta.roi_box; crop: the 256×256 RoI, keypoints in crop pixels."""
        frames_limit: int = 0
        """Only the first N frames of each sequence (0: all)."""

        def check(self) -> list[ConfigProblem]:
            """A known kind and a frame limit >= 0."""
            return [*super().check(), *sequence_problems(self.kind, self.frames_limit)]

    def __init__(self, config: "LabelledSequences.Config") -> None:
        super().__init__(config)
        self.records: list[SequenceRecord] = scan_sequences(config.root, config.sequence)

    def __len__(self) -> int:
        limit = self.config.frames_limit
        return sum(min(len(r), limit) if limit else len(r) for r in self.records)

    def __iter__(self) -> Iterator[Sample]:
        for record in self.records:
            yield from sequence_samples(record, self.config.kind, self.config.frames_limit)

    def fingerprint(self) -> str:
        """Hash of each sequence's meta, ground truth and frame files (names and sizes)."""
        digest = Digest()
        for record in self.records:
            for path in sorted(p for p in record.folder.rglob("*") if p.is_file()):
                digest.add(str(path.relative_to(record.folder))).add(str(path.stat().st_size))
                if path.suffix in (".json", ".csv"):
                    digest.add_file(path)
        return digest.hex()
