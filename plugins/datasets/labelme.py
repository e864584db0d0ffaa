"""`dataset=labelme`: labelled stills in the paper's LabelMe layout (a user's own or generated)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from benchbench.core.camera import MM_PER_PX
from benchbench.core.contracts import Dataset, PluginConfig, Sample, SampleMeta
from benchbench.core.hashing import Digest
from benchbench.core.problems import BadInputError, ConfigProblem, Problem
from benchbench.core.ranges import found, positive
from benchbench.data.labelme import ImageError, LabelMeRecord, layout_help, read_image, scan_split


class LabelMeStills(Dataset):
    """Stills from root/images/<split><suffix>/*.png with root/labels/<split><suffix>/*.json."""

    @dataclass
    class Config(PluginConfig):
        root: str = ""
        """Folder holding images/ and labels/."""
        split: str = "test"
        """train, val or test (any folder name before the suffix)."""
        mm_per_px: float = MM_PER_PX
        """Scale where a label does not carry its own (the paper's)."""
        suffix: str = "256"
        """Folder suffix after the split name: '256' for RoI crops, 'full' for generated full frames."""

        def check(self) -> list[ConfigProblem]:
            """A finite, positive default scale."""
            return [*super().check(), *found(positive("mm_per_px", self.mm_per_px))]

    def __init__(self, config: "LabelMeStills.Config", check_images: bool = True) -> None:
        super().__init__(config)
        root = Path(config.root).expanduser() if config.root else None
        if root is None or not root.is_dir():
            shown = Path(str(root)) if root is not None else Path("(dataset.root is empty)")
            reason = f"no such folder; set dataset.root; {layout_help('<root>', config.split, config.suffix)}"
            raise BadInputError("labelme dataset", [Problem(shown, reason)])
        self.root = root
        self.records: list[LabelMeRecord] = scan_split(root, config.split, config.suffix, check_images)

    def __len__(self) -> int:
        return len(self.records)

    def __iter__(self) -> Iterator[Sample]:
        for index, record in enumerate(self.records):
            try:
                image = read_image(record.image_path)
            except ImageError as exc:  # changed since the scan
                raise BadInputError("labelme dataset", [Problem(record.image_path, str(exc))]) from None
            yield Sample(image=image, keypoints=record.keypoints.copy(), meta=self._meta(index, record))

    def _meta(self, index: int, record: LabelMeRecord) -> SampleMeta:
        """Meta of one still: its labels' own mm_per_px and RoI box where they carry them."""
        extra = record.extra
        roi = extra.get("roi_box")
        return SampleMeta(
            source=str(record.image_path),
            mm_per_px=float(extra.get("mm_per_px", self.config.mm_per_px)),
            sequence=None,
            frame=index,
            roi_box=tuple(int(v) for v in roi) if roi else None,
            group=str(extra["group"]) if extra.get("group") is not None else None,
            extra={k: v for k, v in extra.items() if k not in ("mm_per_px", "roi_box", "group")},
        )

    def fingerprint(self) -> str:
        """Hash of the label contents and of the image names, sizes and contents."""
        digest = Digest()
        for record in self.records:
            for path in (record.label_path, record.image_path):
                digest.add(path.name).add_file(path)
        return digest.hex()
