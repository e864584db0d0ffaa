"""Generating the synthetic stills: RoI crops and, apart from them, full frames, in the paper's LabelMe layout, cached.

The crops and the full frames of a set are two cache folders: a full frame costs as much to render
and write as the scene's five crops together, and only RoI calibration reads them, so they are
generated the first time `kind=full` asks for them.
"""

from __future__ import annotations

import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from tqdm import tqdm

from benchbench.core import paths
from benchbench.core.hashing import key_of
from benchbench.data.cache import (MANIFEST, META, cached_folder, generation_lock, manifest_problem,
                                   without_defaults)
from benchbench.data.labelme import write_sample
from benchbench.data.synthetic.crops import centred_box, crop_boxes
from benchbench.data.synthetic.geometry import DEFAULT_WHEEL_POINT, reference_section_z
from benchbench.data.synthetic.params import BACKGROUNDS
from benchbench.data.synthetic.sampling import sample_scene
from benchbench.data.synthetic.projection import frame_keypoints, lateral_mm_per_px
from benchbench.data.synthetic.render import render
from benchbench.data.synthetic.scene import WEED_SETBACK_MM, Pose, Scene, build_scene, tall_weed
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
    wheel_point: str = DEFAULT_WHEEL_POINT
    """Where P_w lies on the wheel (geometry.WHEEL_POINTS); the images do not depend on it."""
    weeds_share: float = 0.0
    """Share of the scenes with tall weeds in front of the points, as in the sequences' vegetation_occlusion."""

    def key(self) -> dict[str, Any]:
        """The JSON-able parameters plus generator version that the cache is keyed on."""
        return without_defaults({**asdict(self), "version": GENERATOR_VERSION}, wheel_point=DEFAULT_WHEEL_POINT,
                                weeds_share=0.0)

    def folder(self, cache_dir: str | Path | None = None, kind: str = "crop") -> Path:
        """The cache folder of this set's crops, <cache>/synthetic/stills-<hash>, or of its full frames (…-full)."""
        name = f"stills-{key_of(self.key())}"
        return paths.cache_dir(cache_dir) / "synthetic" / (name if kind == "crop" else f"{name}-full")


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


def scene_info(spec: StillsSpec, index: int, scene: Scene, pose: Pose | None = None) -> dict[str, Any]:
    """The extras every label of a scene (in a pose) carries: its scale at P_r1, index, background, seed and
    the count of weeds in front of the points, where there are any."""
    weeds = {"weeds": len(pose.occluders)} if pose is not None and pose.occluders else {}
    return {"mm_per_px": lateral_mm_per_px(scene, pose), "scene": index, "background": scene.params.background,
            "seed": spec.seed, **weeds}


def scene_pose(spec: StillsSpec, index: int, scene: Scene) -> Pose:
    """The still pose of a scene: at rest, with tall weeds in front of the points in `weeds_share` of the scenes.

    The weeds come from a stream of their own, so the rest of every scene is the same whatever the share.
    """
    rng = np.random.default_rng([spec.seed, index, 2])
    if rng.random() >= spec.weeds_share:
        return Pose()
    section = reference_section_z(scene.params.wheel) - WEED_SETBACK_MM
    return Pose(occluders=[tall_weed(rng, float(z)) for z in section + rng.uniform(-120.0, 120.0, int(rng.integers(1, 4)))])


def render_scene(spec: StillsSpec, index: int, root: Path, splits: list[str], kind: str = "crop",
                 split: str | None = None) -> int:
    """Render and write one scene's crops (of `split` only, if given), or (kind='full') its full frame with its
    RoI box; returns images written."""
    rng = scene_rng(spec, index)
    params = sample_scene(rng, (spec.mm_per_px_min, spec.mm_per_px_max), tuple(spec.backgrounds))
    scene = build_scene(params)
    # the RoI boxes follow the flange tip's points whatever P_w is, so every choice crops the same images
    keypoints = frame_keypoints(scene)
    labels = frame_keypoints(scene, wheel_point=spec.wheel_point)
    frame = (params.camera.width, params.camera.height)
    pose = scene_pose(spec, index, scene)
    info = scene_info(spec, index, scene, pose)
    stem = f"scene{index:04d}"
    if kind == "full":
        # the crop boxes are the rng's last draws, so a full frame alone is the scene a crop shows
        roi = centred_box(keypoints, frame)
        write_sample(root, scene_split(spec, index, splits), stem, render(scene, pose), labels,
                     {**info, "roi_box": list(roi)}, suffix="full")
        return 1
    mine = scene_crop_splits(spec, index, splits)
    written = 0
    # every box is drawn, the split's or not, so that each crop's box is the same whatever is generated
    for k, box in enumerate(crop_boxes(keypoints, spec.crops_per_scene, rng, frame)):
        if split is not None and mine[k] != split:
            continue
        crop = render(scene, pose, window=box)
        write_sample(root, mine[k], f"{stem}_crop{k}", crop, crop_offset(labels, box[:2]),
                     {**info, "roi_box": list(box), "crop": k})
        written += 1
    return written


def _work(job: tuple[StillsSpec, int, Path, list[str], str, str]) -> int:
    """Pool entry point: one scene."""
    return render_scene(*job)


def split_scenes(spec: StillsSpec, splits: list[str], kind: str, split: str) -> list[int]:
    """The scenes with images in `split`: with one of its crops, or (kind='full') whose full frame it holds."""
    if kind == "full":
        return [i for i in range(spec.n_scenes) if scene_split(spec, i, splits) == split]
    return [i for i in range(spec.n_scenes) if split in scene_crop_splits(spec, i, splits)]


WHOLE_SET_FILES: tuple[str, ...] = ("images", "labels", MANIFEST, META)
"""What a folder generated before splits were cached apart held at its top."""


def drop_whole_set_layout(root: Path) -> None:
    """Remove the files of a set generated as one folder (all splits under one manifest) from root."""
    if not any((root / name).exists() for name in WHOLE_SET_FILES):
        return
    with generation_lock(root):
        for name in WHOLE_SET_FILES:
            path = root / name
            if path.is_dir():
                shutil.rmtree(path)
            elif path.exists():
                path.unlink()


def first_scenes(whole: Path, scenes: list[int], images_per_scene: Sequence[int], first: int) -> tuple[list[int], Path]:
    """The scenes to generate and their folder: all of a split into `whole`; or, for a run that reads only its first
    `first` images (0: all) while `whole` is not cached, the fewest leading scenes that hold them, into
    <whole>-first<scenes>/ (the same images)."""
    if not first or manifest_problem(whole) is None:
        return scenes, whole
    total = 0
    for taken, images in enumerate(images_per_scene[: len(scenes) - 1], start=1):
        total += images
        if total >= first:
            return scenes[:taken], whole.with_name(f"{whole.name}-first{taken}")
    return scenes, whole


def generate_stills(spec: StillsSpec, cache_dir: str | Path | None = None, workers: int = 0,
                    progress: bool = True, kind: str = "crop", splits: Sequence[str] = SPLITS) -> Path:
    """The folder of the crops of `spec` (or of its full frames, kind='full'), with each of `splits` generated
    first unless cached.

    Each split is a cached folder of its own, <folder>/<split>/ in the LabelMe layout, so a run on the
    test split generates the test scenes alone (a fifth of the default set) and trusts nothing else.
    """
    unknown = [s for s in splits if s not in SPLITS]
    if unknown:
        raise ValueError(f"unknown split {unknown[0]!r}; expected one of {', '.join(SPLITS)}")
    root = spec.folder(cache_dir, kind)
    for split in splits:
        stills_split(spec, split, cache_dir, workers, progress, kind)
    return root


def stills_split(spec: StillsSpec, split: str, cache_dir: str | Path | None = None, workers: int = 0,
                 progress: bool = True, kind: str = "crop", first: int = 0) -> Path:
    """The LabelMe folder of one split of `spec`, generated unless cached; with `first`, where the whole split
    is not cached, a folder of the leading scenes that hold its first `first` images (the same images)."""
    assignment = crop_splits(spec)
    root = spec.folder(cache_dir, kind)
    drop_whole_set_layout(root)
    whole = root / split
    every = split_scenes(spec, assignment, kind, split)
    counts = [1 if kind == "full" else scene_crop_splits(spec, i, assignment).count(split) for i in every]
    scenes, folder = first_scenes(whole, every, counts, first)

    def fill(tmp: Path) -> dict[str, Any]:
        jobs = [(spec, i, tmp, assignment, kind, split) for i in scenes]
        total = sum(counts[: len(scenes)])
        bar = tqdm(total=total, desc=f"synthetic stills ({kind}, {split})", unit=kind, disable=not progress)
        # a scene is a fraction of a second of work: handed out one at a time, they keep every worker
        # busy to the end, even a few scenes on many cores
        for done in render_parallel(_work, jobs, workers, chunksize=1):
            bar.update(done)
        bar.close()
        return {"spec": spec.key(), "kind": f"synthetic_stills_{kind}", "split": split, "counts": {split: total},
                **({"scenes": len(scenes)} if folder != whole else {})}

    return cached_folder(folder, fill)
