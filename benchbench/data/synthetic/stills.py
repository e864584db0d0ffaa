"""Generating the synthetic stills: full frames and RoI crops in the paper's LabelMe layout, cached."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from benchbench.core import paths
from benchbench.data.cache import generation_lock, is_complete, params_hash, publish
from benchbench.data.labelme import write_sample
from benchbench.data.synthetic.crops import centred_box, crop_boxes
from benchbench.data.synthetic.params import BACKGROUNDS
from benchbench.data.synthetic.sampling import sample_scene
from benchbench.data.synthetic.render import frame_keypoints, lateral_mm_per_px, render
from benchbench.data.synthetic.scene import Scene, build_scene
from benchbench.data.workers import render_parallel
from benchbench.core.keypoints import crop_offset

GENERATOR_VERSION = "stills-4"
"""Bump when the look of the rendered stills changes: it is part of the cache key."""
SPLITS: tuple[str, ...] = ("train", "val", "test")


@dataclass
class StillsSpec:
    """What fixes a set of synthetic stills (and so its cache folder)."""

    n_scenes: int = 767
    crops_per_scene: int = 5
    split_ratios: list[float] = field(default_factory=lambda: [6.0, 2.0, 2.0])
    seed: int = 0
    mm_per_px_min: float = 0.6
    mm_per_px_max: float = 1.0
    backgrounds: list[str] = field(default_factory=lambda: list(BACKGROUNDS))

    def key(self) -> dict[str, Any]:
        """The JSON-able parameters plus generator version that the cache is keyed on."""
        return {**asdict(self), "version": GENERATOR_VERSION}

    def folder(self, cache_dir: str | Path | None = None) -> Path:
        """The cache folder of this set: <cache>/synthetic/<hash>."""
        return paths.cache_dir(cache_dir) / "synthetic" / f"stills-{params_hash(self.key())}"


def crop_splits(spec: StillsSpec) -> list[str]:
    """Split of every crop, in scene order: the first share train, then val, then test (paper's counts).

    Scenes are drawn at random, so consecutive scenes are unrelated; at most the one scene on
    each boundary has crops in two splits.
    """
    total = spec.n_scenes * spec.crops_per_scene
    ratios = np.asarray(spec.split_ratios, dtype=np.float64)
    bounds = np.round(np.cumsum(ratios) / ratios.sum() * total).astype(int)
    return [SPLITS[int(np.searchsorted(bounds, i, side="right"))] for i in range(total)]


def scene_rng(spec: StillsSpec, index: int) -> np.random.Generator:
    """The random stream of one scene, independent of how scenes are spread over workers."""
    return np.random.default_rng([spec.seed, index])


def scene_crop_splits(spec: StillsSpec, index: int, splits: list[str]) -> list[str]:
    """The splits of one scene's crops, out of crop_splits(spec)."""
    return splits[index * spec.crops_per_scene:(index + 1) * spec.crops_per_scene]


def scene_split(spec: StillsSpec, index: int, splits: list[str]) -> str:
    """The split a scene as a whole belongs to (its full frame, its swing set): that of most of its crops."""
    # ties go to the first split in SPLITS order: a set's order follows the per-process string hash,
    # so picking from one put a boundary scene's full frame in a different split in each process
    return max(SPLITS, key=scene_crop_splits(spec, index, splits).count)


def scene_info(spec: StillsSpec, index: int, scene: Scene) -> dict[str, Any]:
    """The extras every label of a scene carries: its scale at P_r1, index, background and seed."""
    return {"mm_per_px": lateral_mm_per_px(scene), "scene": index, "background": scene.params.background, "seed": spec.seed}


def render_scene(spec: StillsSpec, index: int, root: Path, splits: list[str]) -> int:
    """Render and write one scene: its full frame (with RoI box) and its crops; returns crops written."""
    rng = scene_rng(spec, index)
    params = sample_scene(rng, (spec.mm_per_px_min, spec.mm_per_px_max), tuple(spec.backgrounds))
    scene = build_scene(params)
    keypoints = frame_keypoints(scene)
    frame = (params.camera.width, params.camera.height)
    roi = centred_box(keypoints, frame)
    info = scene_info(spec, index, scene)
    mine = scene_crop_splits(spec, index, splits)
    full_split = scene_split(spec, index, splits)
    stem = f"scene{index:04d}"
    write_sample(root, full_split, stem, render(scene), keypoints, {**info, "roi_box": list(roi)}, suffix="full")
    for k, box in enumerate(crop_boxes(keypoints, spec.crops_per_scene, rng, frame)):
        crop = render(scene, window=box)
        write_sample(root, mine[k], f"{stem}_crop{k}", crop, crop_offset(keypoints, box[:2]),
                     {**info, "roi_box": list(box), "crop": k})
    return len(mine)


def _work(job: tuple[StillsSpec, int, Path, list[str]]) -> int:
    """Pool entry point: one scene."""
    return render_scene(*job)


def generate_stills(spec: StillsSpec, cache_dir: str | Path | None = None, workers: int = 0,
                    progress: bool = True) -> Path:
    """The folder of the stills of `spec`, generated first unless already cached."""
    final = spec.folder(cache_dir)
    if is_complete(final):
        return final
    with generation_lock(final):
        if is_complete(final):
            return final
        return _generate(spec, final, workers, progress)


def _generate(spec: StillsSpec, final: Path, workers: int, progress: bool) -> Path:
    """Render every scene of `spec` into a temp folder and publish it as `final`."""
    tmp = final.parent / f"{final.name}.tmp-{os.getpid()}"
    splits = crop_splits(spec)
    jobs = [(spec, i, tmp, splits) for i in range(spec.n_scenes)]
    bar = tqdm(total=spec.n_scenes * spec.crops_per_scene, desc="synthetic stills", unit="crop", disable=not progress)
    # a scene is a fraction of a second of work: handed out one at a time, they keep every worker
    # busy to the end, even a few scenes on many cores
    for done in render_parallel(_work, jobs, workers, chunksize=1):
        bar.update(done)
    bar.close()
    counts = {s: splits.count(s) for s in SPLITS}
    return publish(tmp, final, {"spec": spec.key(), "crops": counts, "kind": "synthetic_stills"})
