"""Swing sets: each scene of a split rendered at several wheel positions, everything else fixed.

Where the stills ask "where are the points?", a swing set asks "does the detected D follow the
wheel?": within one set only the flange moves, so the slope of the detected D on the true D
(`disp_gain`) is 1 for a detector that reads D off the image and below 1 for one that guesses a
typical D from the context.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from benchbench.core.hashing import key_of
from benchbench.data.cache import cached_folder
from benchbench.data.labelme import write_sample
from benchbench.data.synthetic.crops import crop_boxes
from benchbench.data.synthetic.projection import frame_keypoints
from benchbench.data.synthetic.render import render
from benchbench.data.synthetic.sampling import sample_scene
from benchbench.data.synthetic.scene import build_scene
from benchbench.data.synthetic.stills import (SPLITS, StillsSpec, crop_splits, first_scenes, scene_info, scene_rng,
                                              scene_split)
from benchbench.data.workers import render_parallel
from benchbench.core.keypoints import crop_offset

SWING_VERSION = "swing-1"
"""Bump when the look of the swing sets changes apart from the stills': it is part of their cache key."""
SWING_MARGIN_MM = 0.5
"""The positions stop this far short of both ends of the play (flange on the gauge face, far end)."""


def swing_clearances(play: float, shifts: int) -> np.ndarray:
    """`shifts` clearances (mm) evenly over the wheel's play, ends included less the margin."""
    return np.linspace(SWING_MARGIN_MM, play - SWING_MARGIN_MM, shifts)


def split_scenes(spec: StillsSpec, split: str) -> list[int]:
    """The scenes whose crops fall (mostly) in `split`: the same scenes as the stills of that split."""
    splits = crop_splits(spec)
    return [i for i in range(spec.n_scenes) if scene_split(spec, i, splits) == split]


def swing_key(spec: StillsSpec, split: str, shifts: int) -> dict[str, Any]:
    """What fixes the swing sets of one split: the stills' key, the split, the shifts and this generator's version."""
    return {**spec.key(), "split": split, "shifts": shifts, "swing": SWING_VERSION}


def swing_folder(spec: StillsSpec, split: str, shifts: int, cache_dir: str | Path | None = None) -> Path:
    """The cache folder of the swing sets of one split: beside the stills, keyed on them and the shifts."""
    key = swing_key(spec, split, shifts)
    return spec.folder(cache_dir).parent / f"swing-{key_of(key)}"


def render_swing(spec: StillsSpec, index: int, shifts: int, root: Path, split: str) -> int:
    """Render one scene at `shifts` wheel positions into one RoI box holding all of them; returns images."""
    params = sample_scene(scene_rng(spec, index), (spec.mm_per_px_min, spec.mm_per_px_max), tuple(spec.backgrounds))
    scenes = [
        build_scene(dataclasses.replace(params, wheel=dataclasses.replace(params.wheel, clearance=float(c))))
        for c in swing_clearances(params.wheel.play, shifts)
    ]
    points = [frame_keypoints(scene) for scene in scenes]
    frame = (params.camera.width, params.camera.height)
    # one box for the whole set, drawn from a stream of its own, so only the flange moves in it
    box = crop_boxes(np.concatenate(points), 1, np.random.default_rng([spec.seed, index, 1]), frame)[0]
    labels = [frame_keypoints(scene, wheel_point=spec.wheel_point) for scene in scenes]
    for k, (scene, keypoints) in enumerate(zip(scenes, labels)):
        info = {**scene_info(spec, index, scene), "roi_box": list(box), "group": f"scene{index:04d}", "shift": k,
                "clearance_mm": scene.params.wheel.clearance}
        write_sample(root, split, f"scene{index:04d}_shift{k}", render(scene, window=box),
                     crop_offset(keypoints, box[:2]), info)
    return shifts


def _work(job: tuple[StillsSpec, int, int, Path, str]) -> int:
    """Pool entry point: one scene's swing set."""
    return render_swing(*job)


def generate_swing(spec: StillsSpec, split: str, shifts: int, cache_dir: str | Path | None = None,
                   workers: int = 0, progress: bool = True, first: int = 0) -> Path:
    """The folder of the swing sets of one split of `spec`, generated first unless already cached; with `first`,
    where the whole split is not cached, a folder of the leading sets that hold its first `first` images."""
    if shifts < 2:
        raise ValueError(f"a swing set needs at least 2 wheel positions, got swing_shifts={shifts}")
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; swing sets exist for {', '.join(SPLITS)}")
    whole = swing_folder(spec, split, shifts, cache_dir)
    every = split_scenes(spec, split)
    scenes, folder = first_scenes(whole, every, [shifts] * len(every), first)

    def fill(tmp: Path) -> dict[str, Any]:
        jobs = [(spec, i, shifts, tmp, split) for i in scenes]
        bar = tqdm(total=len(jobs) * shifts, desc=f"swing sets ({split})", unit="crop", disable=not progress)
        for done in render_parallel(_work, jobs, workers):
            bar.update(done)
        bar.close()
        return {"spec": swing_key(spec, split, shifts), "counts": {split: len(jobs) * shifts}, "kind": "synthetic_swing",
                **({"scenes": len(scenes)} if folder != whole else {})}

    return cached_folder(folder, fill)
