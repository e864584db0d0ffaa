"""Swing sets: each scene of a split rendered at several wheel positions, everything else fixed.

Where the stills ask "where are the points?", a swing set asks "does the detected D follow the
wheel?": within one set only the flange moves, so the slope of the detected D on the true D
(`disp_gain`) is 1 for a detector that reads D off the image and below 1 for one that guesses a
typical D from the context.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from benchbench.core.hashing import key_of
from benchbench.data.cache import cached_folder, without_defaults
from benchbench.data.labelme import write_sample
from benchbench.data.synthetic.crops import crop_boxes
from benchbench.data.synthetic.projection import frame_keypoints
from benchbench.data.synthetic.render import render
from benchbench.data.synthetic.sampling import sample_scene
from benchbench.data.synthetic.scene import Pose, build_scene
from benchbench.data.synthetic.stills import (SPLITS, StillsSpec, crop_splits, first_scenes, scene_info, scene_pose,
                                              scene_rng, scene_split)
from benchbench.data.workers import render_parallel
from benchbench.core.keypoints import crop_offset

SWING_VERSION = "swing-1"
"""Bump when the look of the swing sets changes apart from the stills': it is part of their cache key."""
SWING_MARGIN_MM = 0.5
"""The positions stop this far short of both ends of the play (flange on the gauge face, far end)."""
SWING_CAMERAS = ("rail", "wheel")
"""rail: the camera stays put and the wheel moves in the picture. wheel: the camera rides with the wheel,
as on a bogie frame and in the sequences, so the rail and the track bed move in the picture instead."""


def swing_clearances(play: float, shifts: int) -> np.ndarray:
    """`shifts` clearances (mm) evenly over the wheel's play, ends included less the margin."""
    return np.linspace(SWING_MARGIN_MM, play - SWING_MARGIN_MM, shifts)


def split_scenes(spec: StillsSpec, split: str) -> list[int]:
    """The scenes whose crops fall (mostly) in `split`: the same scenes as the stills of that split."""
    splits = crop_splits(spec)
    return [i for i in range(spec.n_scenes) if scene_split(spec, i, splits) == split]


@dataclass(frozen=True)
class SwingMotion:
    """How the picture changes between the positions of a set besides the wheel."""

    camera: str = "rail"
    """One of SWING_CAMERAS."""
    track_mm: float = 0.0
    """Track travelled from one position to the next (mm): 0 keeps the track bed still, more scrolls it
    under the wheel as in a running train (sleepers, fastenings and ballast pass by)."""

    def key(self) -> dict[str, Any]:
        """The entries of a cache key, less the defaults, so the sets made before they existed keep their key."""
        return without_defaults({"camera": self.camera, "track_mm": self.track_mm}, camera="rail", track_mm=0.0)


def swing_key(spec: StillsSpec, split: str, shifts: int, motion: SwingMotion = SwingMotion()) -> dict[str, Any]:
    """What fixes the swing sets of one split: the stills' key, the split, the shifts, the motion and this generator's version."""
    return {**spec.key(), "split": split, "shifts": shifts, "swing": SWING_VERSION, **motion.key()}


def swing_folder(spec: StillsSpec, split: str, shifts: int, cache_dir: str | Path | None = None,
                 motion: SwingMotion = SwingMotion()) -> Path:
    """The cache folder of the swing sets of one split: beside the stills, keyed on them, the shifts and the motion."""
    key = swing_key(spec, split, shifts, motion)
    return spec.folder(cache_dir).parent / f"swing-{key_of(key)}"


def swing_poses(clearances: np.ndarray, motion: SwingMotion) -> tuple[list[float], list[Pose]]:
    """The wheel's clearance in the scene and the pose of each position of a set."""
    track = [k * motion.track_mm for k in range(len(clearances))]
    if motion.camera == "rail":
        return [float(c) for c in clearances], [Pose(track_mm=t) for t in track]
    # one scene at the first clearance; the wheel, and the camera with it, move by the pose as in a sequence
    return ([float(clearances[0])] * len(clearances),
            [Pose(wheel_dx=float(clearances[0] - c), track_mm=t) for c, t in zip(clearances, track)])


def render_swing(spec: StillsSpec, index: int, shifts: int, root: Path, split: str,
                 motion: SwingMotion = SwingMotion()) -> int:
    """Render one scene at `shifts` wheel positions into one RoI box holding all of them; returns images."""
    params = sample_scene(scene_rng(spec, index), (spec.mm_per_px_min, spec.mm_per_px_max), tuple(spec.backgrounds))
    clearances = swing_clearances(params.wheel.play, shifts)
    scene_at, poses = swing_poses(clearances, motion)
    built = {c: build_scene(dataclasses.replace(params, wheel=dataclasses.replace(params.wheel, clearance=c)))
             for c in dict.fromkeys(scene_at)}
    scenes = [built[c] for c in scene_at]
    weeds = scene_pose(spec, index, scenes[0]).occluders
    poses = [dataclasses.replace(pose, occluders=weeds) for pose in poses]
    points = [frame_keypoints(scene, pose) for scene, pose in zip(scenes, poses)]
    frame = (params.camera.width, params.camera.height)
    # one box for the whole set, drawn from a stream of its own, so only the flange (or the rail) moves in it
    box = crop_boxes(np.concatenate(points), 1, np.random.default_rng([spec.seed, index, 1]), frame)[0]
    for k, (scene, pose, clearance) in enumerate(zip(scenes, poses, clearances)):
        keypoints = frame_keypoints(scene, pose, wheel_point=spec.wheel_point)
        info = {**scene_info(spec, index, scene, pose), "roi_box": list(box), "group": f"scene{index:04d}", "shift": k,
                "clearance_mm": float(clearance), "camera": motion.camera, "track_mm": pose.track_mm}
        write_sample(root, split, f"scene{index:04d}_shift{k}", render(scene, pose, window=box),
                     crop_offset(keypoints, box[:2]), info)
    return shifts


def _work(job: tuple[StillsSpec, int, int, Path, str, SwingMotion]) -> int:
    """Pool entry point: one scene's swing set."""
    return render_swing(*job)


def generate_swing(spec: StillsSpec, split: str, shifts: int, cache_dir: str | Path | None = None,
                   workers: int = 0, progress: bool = True, first: int = 0, motion: SwingMotion = SwingMotion()) -> Path:
    """The folder of the swing sets of one split of `spec`, generated first unless already cached; with `first`,
    where the whole split is not cached, a folder of the leading sets that hold its first `first` images."""
    if shifts < 2:
        raise ValueError(f"a swing set needs at least 2 wheel positions, got swing_shifts={shifts}")
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; swing sets exist for {', '.join(SPLITS)}")
    if motion.camera not in SWING_CAMERAS:
        raise ValueError(f"unknown swing camera {motion.camera!r}; expected one of {', '.join(SWING_CAMERAS)}")
    whole = swing_folder(spec, split, shifts, cache_dir, motion)
    every = split_scenes(spec, split)
    scenes, folder = first_scenes(whole, every, [shifts] * len(every), first)

    def fill(tmp: Path) -> dict[str, Any]:
        jobs = [(spec, i, shifts, tmp, split, motion) for i in scenes]
        bar = tqdm(total=len(jobs) * shifts, desc=f"swing sets ({split})", unit="crop", disable=not progress)
        for done in render_parallel(_work, jobs, workers):
            bar.update(done)
        bar.close()
        return {"spec": swing_key(spec, split, shifts, motion), "counts": {split: len(jobs) * shifts}, "kind": "synthetic_swing",
                **({"scenes": len(scenes)} if folder != whole else {})}

    return cached_folder(folder, fill)
