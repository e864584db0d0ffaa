"""`dataset=video`: a user's unlabelled video file with its scale (and optional RoI box, fps)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from benchbench.core.camera import FPS, MM_PER_PX
from benchbench.core.contracts import Dataset, PluginConfig, Sample, SampleMeta
from benchbench.core.hashing import Digest
from benchbench.core.problems import BadInputError, ConfigProblem, Problem, raise_if_any
from benchbench.core.ranges import at_least, found
from benchbench.data.values import box_problem, name_problem, positive_problem
from benchbench.data.video import VideoError, VideoInfo, iter_video, probe_video


class VideoFile(Dataset):
    """Frames of one video (keypoints None); mm_per_px, roi_box and fps from the config or a meta JSON."""

    @dataclass
    class Config(PluginConfig):
        path: str = ""
        """The video file (anything OpenCV's FFmpeg reads: mp4, avi, mkv, ...)."""
        meta: str = ""
        """Optional JSON beside it with mm_per_px, roi_box [x, y, w, h], fps (override the fields below)."""
        mm_per_px: float = MM_PER_PX
        roi_box: list[int] = field(default_factory=list)
        """[x, y, w, h] of the RoI in the frame; empty: unknown (a RoI locator must find it)."""
        fps: float = 0.0
        """0: the file's own frame rate."""
        sequence: str = ""
        """Name of the sequence; empty: the file's stem."""
        frames_limit: int = 0
        """Read at most this many frames (0: all)."""

        def check(self) -> list[ConfigProblem]:
            """0 or more frames."""
            return [*super().check(), *found(at_least("frames_limit", self.frames_limit, 0, integer=True))]

    def __init__(self, config: "VideoFile.Config") -> None:
        super().__init__(config)
        problems: list[Problem] = []
        path = Path(config.path).expanduser()
        info: VideoInfo | None = None
        if not config.path:
            problems.append(Problem(Path("(dataset.path is empty)"), "set dataset.path to a video file"))
        else:
            try:
                info = probe_video(path)
            except VideoError as exc:
                problems.append(Problem(path, str(exc)))
        settings = {"mm_per_px": config.mm_per_px, "roi_box": list(config.roi_box), "fps": config.fps}
        if config.meta:
            settings.update(self._read_meta(Path(config.meta).expanduser(), problems))
        roi = settings["roi_box"]
        checks = {
            "roi_box": box_problem(roi) if roi else None,
            "mm_per_px": positive_problem(settings["mm_per_px"], "mm_per_px"),
            # 0 stands for the file's own frame rate
            "fps": positive_problem(settings["fps"], "fps (or 0: the file's own)") if settings["fps"] != 0 else None,
        }
        problems.extend(Problem(Path(config.meta or f"dataset.{key}"), problem) for key, problem in checks.items() if problem)
        # the name goes into the run folder's file names (<sequence>.mp4)
        named = name_problem(config.sequence or path.stem, "the sequence's name") if config.path else None
        if named:
            problems.append(Problem(Path("dataset.sequence" if config.sequence else config.path), named))
        raise_if_any(problems, "video dataset")
        assert info is not None
        self.info = info
        self.path = path
        self.mm_per_px = float(settings["mm_per_px"])
        self.roi_box = tuple(int(v) for v in roi) if roi else None
        # a header without a usable frame rate (0, NaN) falls back to the paper's camera's
        self.fps = float(settings["fps"]) or (info.fps if positive_problem(info.fps, "fps") is None else FPS)
        self.name = config.sequence or path.stem

    @staticmethod
    def _read_meta(path: Path, problems: list[Problem]) -> dict:
        """The overriding fields of a meta JSON; problems noted instead of raised."""
        try:
            data = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
            problems.append(Problem(path, f"meta not readable JSON ({exc})"))
            return {}
        if not isinstance(data, dict):
            problems.append(Problem(path, "meta must be a JSON object"))
            return {}
        return {k: data[k] for k in ("mm_per_px", "roi_box", "fps") if k in data and data[k] is not None}

    def __len__(self) -> int:
        limit = self.config.frames_limit
        return min(self.info.frames, limit) if limit else self.info.frames

    def __iter__(self) -> Iterator[Sample]:
        try:
            for index, frame in enumerate(iter_video(self.path, self.config.frames_limit)):
                yield Sample(frame, None, SampleMeta(
                    source=str(self.path), mm_per_px=self.mm_per_px, sequence=self.name, frame=index,
                    time_s=index / self.fps, fps=self.fps, roi_box=self.roi_box,
                ))
        except VideoError as exc:
            raise BadInputError("video dataset", [Problem(self.path, str(exc))]) from None

    def fingerprint(self) -> str:
        """Hash of the file's name, size and modification time."""
        stat = self.path.stat()
        return Digest(f"{self.path.name}:{stat.st_size}:{stat.st_mtime_ns}").hex()
