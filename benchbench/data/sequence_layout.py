"""The labelled-sequence layout: one folder per sequence with a video (or PNG frames), gt.csv, meta.json.

    <root>/<sequence>/meta.json   fps, mm_per_px, frames, optional roi_box [x, y, w, h], speed_kmh,
                                  corner_cases [{label, start_frame, end_frame}], ...
    <root>/<sequence>/gt.csv      one row per frame: frame, x_w, y_w, x_r1, y_r1, x_r2, y_r2
                                  (full-frame pixels), optional time_s, d_mm, speed_kmh, corner_case
    <root>/<sequence>/video.mp4   (or video.avi, or frames/000000.png ...)
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from benchbench.core.camera import FPS
from benchbench.core.contracts import Sample, SampleMeta
from benchbench.data.labelme import ImageError, read_image, write_image
from benchbench.core.problems import Problem, raise_if_any
from benchbench.data.video import VideoError, VideoWriter, iter_video, probe_video
from benchbench.core.keypoints import crop_offset
from benchbench.data.values import box_outside_problem, box_problem, name_problem, outside_problem, positive_problem

META = "meta.json"
GT = "gt.csv"
VIDEO_NAMES: tuple[str, ...] = ("video.mp4", "video.avi")
FRAMES_DIR = "frames"
POINT_COLUMNS: tuple[str, ...] = ("x_w", "y_w", "x_r1", "y_r1", "x_r2", "y_r2")
MAX_TIME_STEP_FRAMES = 10
"""The longest step of gt.csv's time_s between two rows, in frame intervals (1 / fps): a camera dropping nine frames."""
GT_COLUMNS: tuple[str, ...] = ("frame", "time_s", *POINT_COLUMNS, "d_mm", "speed_kmh", "corner_case")


@dataclass
class SequenceRecord:
    """One checked sequence folder: meta, per-frame ground truth and where its frames are."""

    folder: Path
    meta: dict[str, Any]
    keypoints: np.ndarray
    """(frames, 3, 2) float32 full-frame pixels."""
    time_s: np.ndarray
    corner_case: list[str | None]
    video: Path | None
    frame_files: list[Path] | None

    @property
    def name(self) -> str:
        """The sequence's name (meta 'name', else the folder's)."""
        return str(self.meta.get("name") or self.folder.name)

    def __len__(self) -> int:
        return len(self.keypoints)

    def frames(self, limit: int = 0) -> Iterator[np.ndarray]:
        """The full RGB frames in order."""
        if self.video is not None:
            yield from iter_video(self.video, limit)
            return
        files = self.frame_files or []
        for path in files[:limit] if limit else files:
            try:
                image = read_image(path)
            except ImageError as exc:
                raise_if_any([Problem(path, f"frame {exc}")], f"sequence {self.name}")
            yield image


class SequenceWriter:
    """Writes one sequence folder: frames as they come, then gt.csv and meta.json (last: marks it complete)."""

    def __init__(self, folder: Path, fmt: str, fps: float, size: tuple[int, int]) -> None:
        if fmt not in ("video", "png"):
            raise ValueError(f"sequence format must be 'video' or 'png', got {fmt!r}")
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)
        self.video = VideoWriter(folder / VIDEO_NAMES[0], fps, size) if fmt == "video" else None
        self.count = 0
        if fmt == "png":
            (folder / FRAMES_DIR).mkdir(exist_ok=True)

    def add(self, frame: np.ndarray) -> None:
        """Append one RGB frame."""
        if self.video is not None:
            self.video.write(frame)
        else:
            write_image(self.folder / FRAMES_DIR / f"{self.count:06d}.png", frame)
        self.count += 1

    def finish(self, rows: list[dict[str, Any]], meta: dict[str, Any]) -> None:
        """Close the video, write the ground truth and the meta."""
        if self.video is not None:
            self.video.close()
        with open(self.folder / GT, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(GT_COLUMNS))
            writer.writeheader()
            writer.writerows(rows)
        (self.folder / META).write_text(json.dumps(meta, indent=1))


def gt_row(frame: int, time_s: float, keypoints: np.ndarray, d_mm: float, speed_kmh: float,
           corner_case: str | None) -> dict[str, Any]:
    """One gt.csv row."""
    flat = np.asarray(keypoints, dtype=np.float64).reshape(-1)
    row: dict[str, Any] = {"frame": frame, "time_s": repr(float(time_s))}
    row.update({name: f"{value:.4f}" for name, value in zip(POINT_COLUMNS, flat)})
    row.update({"d_mm": f"{d_mm:.4f}", "speed_kmh": f"{speed_kmh:.3f}", "corner_case": corner_case or ""})
    return row


def _read_meta(folder: Path, problems: list[Problem]) -> dict[str, Any] | None:
    """meta.json of a folder, checked for fps and mm_per_px; None (with a problem noted) if unusable."""
    path = folder / META
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        problems.append(Problem(path, "missing (needs fps and mm_per_px)"))
        return None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:  # RecursionError: nested too deep
        problems.append(Problem(path, f"not readable UTF-8 JSON ({exc})"))
        return None
    if not isinstance(meta, dict):
        problems.append(Problem(path, f"must be a JSON object with fps and mm_per_px, got {type(meta).__name__}"))
        return None
    bad = [problem for problem in (
        positive_problem(meta.get("fps"), "fps"),
        positive_problem(meta.get("mm_per_px"), "mm_per_px"),
        box_problem(meta["roi_box"]) if meta.get("roi_box") is not None else None,
        name_problem(meta.get("name") or folder.name, "name (meta.json's, else the folder's)"),
    ) if problem]
    if bad:
        problems.append(Problem(path, "; ".join(bad)))
        return None
    return meta


def _read_gt(path: Path, fps: float, problems: list[Problem]) -> tuple[np.ndarray, np.ndarray, list] | None:
    """Keypoints, times and corner-case labels from gt.csv; None (with a problem noted) if unusable."""
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
    except FileNotFoundError:
        problems.append(Problem(path, f"missing (columns: frame, {', '.join(POINT_COLUMNS)})"))
        return None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        problems.append(Problem(path, f"not a readable UTF-8 CSV file ({exc})"))
        return None
    if not rows:
        problems.append(Problem(path, "no rows"))
        return None
    missing = [c for c in ("frame", *POINT_COLUMNS) if c not in rows[0]]
    if missing:
        problems.append(Problem(path, f"missing columns: {', '.join(missing)}"))
        return None
    try:
        frames = np.array([int(r["frame"]) for r in rows])
        points = np.array([[float(r[c]) for c in POINT_COLUMNS] for r in rows], dtype=np.float32).reshape(-1, 3, 2)
        times = np.array([float(r["time_s"]) if r.get("time_s") else f / fps for r, f in zip(rows, frames)])
    except (TypeError, ValueError) as exc:  # TypeError: a row shorter than the header
        problems.append(Problem(path, f"non-numeric value ({exc})"))
        return None
    if not np.isfinite(times).all():
        problems.append(Problem(path, "time_s must be finite"))
        return None
    steps = np.diff(times)
    # speeds and the tracker's rules divide by these steps: a repeat, a step back or a jump makes them wrong
    if len(steps) and not ((steps > 0).all() and (steps <= MAX_TIME_STEP_FRAMES / fps).all()):
        bad = int(np.flatnonzero((steps <= 0) | (steps > MAX_TIME_STEP_FRAMES / fps))[0])
        problems.append(Problem(path, f"time_s must increase by more than 0 and at most {MAX_TIME_STEP_FRAMES} frames "
                                      f"({MAX_TIME_STEP_FRAMES / fps:g} s at {fps:g} fps) per row; frame {bad + 1} has "
                                      f"{float(times[bad + 1])!r} after {float(times[bad])!r}"))
        return None
    if not np.array_equal(frames, np.arange(len(frames))):
        problems.append(Problem(path, "frame column must count 0, 1, 2, ... one row per frame"))
        return None
    corners = [r.get("corner_case") or None for r in rows]
    # a label is written into predictions.csv: a spreadsheet would run one starting with = as a formula
    wrong = next(filter(None, (name_problem(label, "corner_case") for label in corners if label)), None)
    if wrong:
        problems.append(Problem(path, wrong))
        return None
    return points, times, corners


def read_sequence(folder: Path, problems: list[Problem]) -> SequenceRecord | None:
    """Check one sequence folder; every problem found is appended; None if it is unusable."""
    meta = _read_meta(folder, problems)
    gt = _read_gt(folder / GT, float(meta["fps"]) if meta else FPS, problems)
    video = next((folder / n for n in VIDEO_NAMES if (folder / n).is_file()), None)
    frame_files: list[Path] | None = None
    count: int | None = None
    if video is not None:
        try:
            info = probe_video(video)
        except VideoError as exc:
            problems.append(Problem(video, str(exc)))
            return None
        count, size = info.frames, (info.width, info.height)
    elif (folder / FRAMES_DIR).is_dir():
        frame_files = numbered_frames(folder / FRAMES_DIR, problems)
        if frame_files is None:
            return None
        try:
            first = read_image(frame_files[0])
        except ImageError as exc:
            problems.append(Problem(frame_files[0], f"frame {exc}"))
            return None
        count, size = len(frame_files), (first.shape[1], first.shape[0])
    else:
        problems.append(Problem(folder, f"no {' or '.join(VIDEO_NAMES)} and no {FRAMES_DIR}/*.png"))
        return None
    if meta is None or gt is None:
        return None
    points, times, corner = gt
    if count is not None and count > 0 and count != len(points):
        problems.append(Problem(folder / GT, f"{len(points)} rows but the frames source has {count} frames"))
        return None
    outside = outside_problem(points, *size)
    if outside:
        problems.append(Problem(folder / GT, f"full-frame {outside}"))
        return None
    beyond = box_outside_problem(meta.get("roi_box"), *size)
    if beyond:
        problems.append(Problem(folder / META, beyond))
        return None
    return SequenceRecord(folder, meta, points, times, corner, video, frame_files if video is None else None)


def numbered_frames(folder: Path, problems: list[Problem]) -> list[Path] | None:
    """The PNG frames of a frames/ folder in number order; None (with a problem noted) unless named 0, 1, 2, ... without gaps."""
    files = list(folder.glob("*.png"))
    if not files:
        problems.append(Problem(folder, "no *.png frames"))
        return None
    named = [p for p in files if not p.stem.isdigit()]
    if named:
        problems.append(Problem(named[0], "frame files must be named by their number (000000.png, 000001.png, ...)"))
        return None
    ordered = sorted(files, key=lambda p: (int(p.stem), p.name))
    # the k-th frame must be number k: a gap would shift every later frame against its gt.csv row
    wrong = next((k for k, p in enumerate(ordered) if int(p.stem) != k), None)
    if wrong is not None:
        number = int(ordered[wrong].stem)
        found = f"frame {wrong} is missing before it" if number > wrong else f"it repeats frame {number}"
        problems.append(Problem(ordered[wrong], f"frame files must be numbered 0, 1, 2, ... without gaps or repeats; {found}"))
        return None
    return ordered


def scan_sequences(root: str | Path, sequence: str = "all") -> list[SequenceRecord]:
    """Every sequence under root (or the one named), checked; raises BadInputError listing each bad file."""
    if not str(root):  # Path("") is the working directory, which is never meant
        raise_if_any([Problem(Path("(dataset.root is empty)"), f"set dataset.root; {__doc__.splitlines()[0]}")],
                     "labelled sequences")
    root = Path(root).expanduser()
    if not root.is_dir():
        raise_if_any([Problem(root, f"no such folder; {__doc__.splitlines()[0]}")], "labelled sequences")
    if (root / META).is_file() or (root / GT).is_file():
        folders = [root]
    else:
        folders = sorted(p for p in root.iterdir() if p.is_dir())
    if sequence not in ("all", ""):
        folders = [f for f in folders if f.name == sequence]
        if not folders:
            names = ", ".join(p.name for p in sorted(root.iterdir()) if p.is_dir())
            raise_if_any([Problem(root / sequence, f"no such sequence; found: {names}")], "labelled sequences")
    problems: list[Problem] = []
    if not folders:
        problems.append(Problem(root, "no sequence folders (each needs meta.json, gt.csv and a video or frames/)"))
    records = [r for r in (read_sequence(f, problems) for f in folders) if r is not None]
    raise_if_any(problems, f"labelled sequences under {root}")
    return records


def sequence_samples(record: SequenceRecord, kind: str = "full", limit: int = 0, source: str = "") -> Iterator[Sample]:
    """The frames of one sequence as Samples; kind='crop' cuts the meta's RoI box (256×256)."""
    meta = record.meta
    roi = tuple(int(v) for v in meta["roi_box"]) if meta.get("roi_box") else None
    if kind == "crop" and roi is None:
        raise_if_any([Problem(record.folder / META, "kind=crop needs roi_box")], f"sequence {record.name}")
    for index, frame in enumerate(record.frames(limit)):
        keypoints = record.keypoints[index].copy()
        if kind == "crop":
            x, y, w, h = roi
            frame = np.ascontiguousarray(frame[y:y + h, x:x + w])
            keypoints = crop_offset(keypoints, (x, y))
        yield Sample(
            image=frame, keypoints=keypoints,
            meta=SampleMeta(
                source=source or str(record.folder), mm_per_px=float(meta["mm_per_px"]), sequence=record.name,
                frame=index, time_s=float(record.time_s[index]), fps=float(meta["fps"]), roi_box=roi,
                corner_case=record.corner_case[index],
            ),
        )
