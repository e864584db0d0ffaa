"""Synthetic stills: exact geometry, crops, caching and determinism, and that the task must be learnt."""

from __future__ import annotations

import dataclasses
import itertools
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from benchbench.core.config import build_plugin
from benchbench.data.synthetic.geometry import WHEEL_POINTS, keypoints_3d, wheel_inner_face_x, wheel_point_offset
from benchbench.data.synthetic.params import BACKGROUNDS
from benchbench.data.synthetic.sampling import sample_scene
from benchbench.data.synthetic.projection import frame_keypoints, lateral_mm_per_px
from benchbench.data.synthetic.render import render
from benchbench.data.synthetic.scene import build_scene
from benchbench.data.synthetic.stills import StillsSpec, crop_splits, generate_stills
from benchbench.core.keypoints import displacement_mm

N_SCENES = 12


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def stills(cache: Path) -> dict[str, list]:
    """All crops of a small generated set, by split."""
    out = {}
    for split in ("train", "val", "test"):
        config = {"name": "synthetic_stills", "n_scenes": N_SCENES, "split": split, "cache_dir": str(cache), "workers": 2}
        out[split] = list(build_plugin("dataset", config))
    return out


@pytest.fixture(scope="module")
def scenes() -> list:
    rng = np.random.default_rng(123)
    return [build_scene(sample_scene(rng, backgrounds=(kind,))) for kind in BACKGROUNDS]


def test_paper_split_counts() -> None:
    splits = crop_splits(StillsSpec())
    assert len(splits) == 3835
    assert [splits.count(s) for s in ("train", "val", "test")] == [2301, 767, 767]
    # no scene has crops in both train and test
    per_scene = [set(splits[i * 5:(i + 1) * 5]) for i in range(767)]
    assert not any({"train", "test"} <= s for s in per_scene)


@pytest.mark.parametrize("wheel_point", WHEEL_POINTS)
def test_points_follow_the_scene_geometry(scenes: list, wheel_point: str) -> None:
    for scene in scenes:
        p = scene.params
        points = frame_keypoints(scene, wheel_point=wheel_point)
        world = keypoints_3d(p.rail, p.wheel, wheel_point=wheel_point)
        np.testing.assert_allclose(points, scene.camera.project(world), atol=1e-3)
        # P_w lies on the wheel's surface in the points' cross-section, on the circle of its profile vertex
        radius = np.hypot(world[0, 1] - p.wheel.radius, world[0, 2])
        assert radius - p.wheel.radius == pytest.approx(dict(flange_tip=p.wheel.flange_height,
                                                             inner_face=p.wheel.flange_height - 6.0)[wheel_point])
        # the rail head width and the flange position come back in mm through mm_per_px
        scale = lateral_mm_per_px(scene)
        assert scale == pytest.approx(p.camera.mm_per_px, rel=0.1)
        # perspective: the camera sees the rail head obliquely, so its far edge is foreshortened
        width_mm = (points[2, 0] - points[1, 0]) * scale
        assert width_mm == pytest.approx(p.rail.head_width, rel=0.1)
        expected_d = wheel_inner_face_x(p.wheel) + wheel_point_offset(p.wheel, wheel_point)
        assert displacement_mm(points, scale) == pytest.approx(expected_d, abs=2.5)


@pytest.mark.parametrize("wheel_point", WHEEL_POINTS)
def test_points_sit_on_wheel_and_rail_edges(scenes: list, wheel_point: str) -> None:
    """Across P_w the image changes from flange to what lies beside it: it sits on an edge."""
    for scene in scenes:
        image = cv2.cvtColor(render(scene), cv2.COLOR_RGB2GRAY).astype(np.float32)
        gradient = cv2.magnitude(cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=3))
        typical = float(np.median(gradient))
        x, y = np.round(frame_keypoints(scene, wheel_point=wheel_point)[0]).astype(int)
        # 1.5×: dark steel over a rusty rail web in a dim scene is a weak edge, but an edge
        assert gradient[y - 3:y + 4, x - 3:x + 4].max() > 1.5 * typical


def test_a_window_renders_like_that_part_of_the_full_frame(scenes: list) -> None:
    scene = scenes[0]
    full = render(scene).astype(np.int16)
    x, y = np.round(frame_keypoints(scene).mean(axis=0)).astype(int) - 128
    crop = render(scene, window=(x, y, 256, 256)).astype(np.int16)
    inner = np.abs(crop - full[y:y + 256, x:x + 256])[8:-8, 8:-8]
    assert inner.mean() < 0.05 and np.percentile(inner, 99) <= 1


def test_crops_hold_their_points_at_different_places(stills: dict) -> None:
    samples = [s for split in stills.values() for s in split]
    assert len(samples) == N_SCENES * 5
    points = np.stack([s.keypoints for s in samples])
    assert points.min() >= 8 and points.max() <= 247
    # not at a fixed place: each point spreads over much of the crop
    assert (points.std(axis=0) > 20).all()
    by_scene: dict[int, list] = {}
    for s in samples:
        by_scene.setdefault(s.meta.extra["scene"], []).append(s.keypoints[1])
    for positions in by_scene.values():
        p = np.asarray(positions)
        gaps = np.linalg.norm(p[:, None] - p[None], axis=-1)[np.triu_indices(len(p), 1)]
        assert gaps.min() > 4.0


def test_crop_meta_carries_scale_and_box(stills: dict) -> None:
    sample = stills["train"][0]
    assert 0.5 <= sample.meta.mm_per_px <= 1.1
    assert sample.meta.roi_box[2:] == (256, 256) and sample.meta.sequence is None
    assert sample.image.shape == (256, 256, 3) and sample.image.dtype == np.uint8


def test_full_frames_carry_roi_box_around_points(cache: Path) -> None:
    config = {"name": "synthetic_stills", "n_scenes": N_SCENES, "split": "train", "kind": "full", "cache_dir": str(cache)}
    for sample in build_plugin("dataset", config):
        assert sample.image.shape == (1080, 1920, 3)
        x, y, w, h = sample.meta.roi_box
        assert ((sample.keypoints >= [x, y]) & (sample.keypoints < [x + w, y + h])).all()


def _colour_near(image: np.ndarray, point: np.ndarray) -> np.ndarray:
    x, y = np.round(point).astype(int)
    return image[y - 1:y + 2, x - 1:x + 2].reshape(-1, 3).mean(axis=0)


def test_points_are_not_marked_by_a_colour(stills: dict) -> None:
    """The colour at each point is found elsewhere in the crop, and a colour detector fails."""
    for sample in stills["test"]:
        image = cv2.blur(sample.image.astype(np.float32), (3, 3))
        yy, xx = np.mgrid[0:256, 0:256]
        far = np.min([np.hypot(xx - x, yy - y) for x, y in sample.keypoints], axis=0) > 20
        for point in sample.keypoints:
            distance = np.linalg.norm(image - _colour_near(image, point), axis=-1)
            assert (distance[far] < 12).sum() >= 50
    # the colour of P_w learnt on train crops, looked up in test crops, lands far from P_w
    target = np.mean([_colour_near(s.image.astype(np.float32), s.keypoints[0]) for s in stills["train"]], axis=0)
    hits = 0
    for sample in stills["test"]:
        blurred = cv2.blur(sample.image.astype(np.float32), (3, 3))
        y, x = np.unravel_index(np.argmin(np.linalg.norm(blurred - target, axis=-1)), (256, 256))
        hits += np.hypot(x - sample.keypoints[0, 0], y - sample.keypoints[0, 1]) < 5
    assert hits / len(stills["test"]) < 0.2


def test_points_are_not_marked_by_a_texture(stills: dict) -> None:
    """A mean 9×9 patch around P_w learnt on train crops does not find P_w in test crops."""
    def patch(sample) -> np.ndarray:
        x, y = np.round(sample.keypoints[0]).astype(int)
        return sample.image[y - 4:y + 5, x - 4:x + 5].astype(np.float32)

    template = np.mean([patch(s) for s in stills["train"]], axis=0)
    hits = 0
    for sample in stills["test"]:
        score = cv2.matchTemplate(sample.image.astype(np.float32), template, cv2.TM_SQDIFF)
        y, x = np.unravel_index(np.argmin(score), score.shape)
        hits += np.hypot(x + 4 - sample.keypoints[0, 0], y + 4 - sample.keypoints[0, 1]) < 5
    assert hits / len(stills["test"]) < 0.3


def test_the_wheel_point_moves_p_w_alone_on_the_same_images(stills: dict, cache: Path) -> None:
    """wheel_point=inner_face: the crops of the default set, P_r1 and P_r2 as they were, P_w on the inner face."""
    config = {"name": "synthetic_stills", "n_scenes": N_SCENES, "split": "test", "cache_dir": str(cache), "workers": 2}
    inner = list(build_plugin("dataset", {**config, "wheel_point": "inner_face"}))
    tip = stills["test"]
    assert [s.meta.roi_box for s in inner] == [s.meta.roi_box for s in tip]
    for a, b in zip(inner, tip):
        np.testing.assert_array_equal(a.image, b.image)
        np.testing.assert_array_equal(a.keypoints[1:], b.keypoints[1:])
        # the inner face lies 7 mm on the gauge side of the tip: some 7–12 px left of it at 0.6–1 mm/px
        assert 5.0 < (b.keypoints[0, 0] - a.keypoints[0, 0]) * b.meta.mm_per_px < 9.0
    # a parameter left at its default keeps the folders of the sets made before it existed
    assert "wheel_point" not in StillsSpec().key() and StillsSpec(wheel_point="inner_face").key()["wheel_point"] == "inner_face"


def test_generation_is_deterministic_and_cached(tmp_path: Path) -> None:
    spec = StillsSpec(n_scenes=2, seed=5)
    first = generate_stills(spec, tmp_path / "a", workers=1, progress=False)
    second = generate_stills(spec, tmp_path / "b", workers=1, progress=False)
    files = sorted(p.relative_to(first) for p in first.rglob("*.png"))
    assert len(files) == 10  # the crops; full frames are a folder of their own
    for rel in files:
        assert (first / rel).read_bytes() == (second / rel).read_bytes()
    stamp = (first / files[0]).stat().st_mtime_ns
    assert generate_stills(spec, tmp_path / "a", workers=1, progress=False) == first
    assert (first / files[0]).stat().st_mtime_ns == stamp
    other = generate_stills(StillsSpec(n_scenes=2, seed=6), tmp_path / "a", workers=1, progress=False)
    assert other != first


def test_full_frames_are_generated_apart_from_the_crops_when_asked_for(tmp_path: Path) -> None:
    spec = StillsSpec(n_scenes=2, seed=5)
    crops = generate_stills(spec, tmp_path, workers=1, progress=False)
    assert not list(crops.glob("*/images/*full/*.png"))
    full = generate_stills(spec, tmp_path, workers=1, progress=False, kind="full")
    assert full == crops.with_name(crops.name + "-full")
    assert len(list(full.glob("*/images/*full/*.png"))) == 2 and not list(full.glob("*/images/*256/*.png"))


def test_a_run_generates_only_the_split_it_reads(tmp_path: Path) -> None:
    spec = StillsSpec(n_scenes=6, seed=5)
    test = build_plugin("dataset", {"name": "synthetic_stills", "n_scenes": 6, "seed": 5, "split": "test",
                                    "cache_dir": str(tmp_path / "one"), "workers": 1})
    root = spec.folder(tmp_path / "one")
    assert not root.exists()  # nothing is generated before the data is read
    assert len(test) == crop_splits(spec).count("test") == 6
    assert sorted(p.name for p in root.iterdir() if p.is_dir()) == ["test"]
    # the same crops, byte for byte, as a generation of every split writes
    whole = generate_stills(spec, tmp_path / "all", workers=1, progress=False)
    for image in (root / "test").rglob("*.png"):
        assert image.read_bytes() == (whole / image.relative_to(root)).read_bytes()
    assert sorted(p.name for p in whole.iterdir() if p.is_dir()) == ["test", "train", "val"]


@pytest.mark.parametrize("swing_shifts", [0, 3])
def test_a_limited_run_generates_only_the_scenes_of_its_first_images(tmp_path: Path, swing_shifts: int) -> None:
    node = {"name": "synthetic_stills", "n_scenes": 30, "seed": 5, "split": "val", "workers": 1,
            "swing_shifts": swing_shifts}
    limited = build_plugin("dataset", {**node, "cache_dir": str(tmp_path / "limited")})
    limited.take(4)
    first = list(itertools.islice(limited, 4))
    folders = [p for p in (tmp_path / "limited").rglob("manifest.json")]
    (folder,) = folders
    assert "-first" in folder.parent.name
    whole = list(build_plugin("dataset", {**node, "cache_dir": str(tmp_path / "whole")}))
    assert len(first) == 4 and len(limited) < len(whole)
    for mine, theirs in zip(first, whole):  # the same images, labels and meta as the whole split's first ones
        assert np.array_equal(mine.image, theirs.image) and np.array_equal(mine.keypoints, theirs.keypoints)
        assert dataclasses.replace(mine.meta, source="") == dataclasses.replace(theirs.meta, source="")
    # a whole split in the cache is read as it is
    cached = build_plugin("dataset", {**node, "cache_dir": str(tmp_path / "whole")})
    cached.take(4)
    assert len(cached) == len(whole)
    assert limited.fingerprint() == cached.fingerprint()


def test_a_set_generated_as_one_folder_is_replaced_by_split_folders(tmp_path: Path) -> None:
    spec = StillsSpec(n_scenes=2, seed=5)
    root = spec.folder(tmp_path)
    (root / "images" / "train256").mkdir(parents=True)
    (root / "manifest.json").write_text("{}")
    generate_stills(spec, tmp_path, workers=1, progress=False, splits=["val"])
    assert not (root / "images").exists() and not (root / "manifest.json").exists()
    assert (root / "val" / "manifest.json").is_file()
    with pytest.raises(ValueError, match="unknown split 'dev'"):
        generate_stills(spec, tmp_path, workers=1, progress=False, splits=["dev"])


def test_an_edited_or_truncated_cache_is_generated_again(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = StillsSpec(n_scenes=2, seed=5)
    root = generate_stills(spec, tmp_path, workers=1, progress=False)
    image = sorted(root.rglob("*.png"))[0]
    folder = image.parents[2]  # the image's split, a cached folder of its own
    label = sorted((folder / "labels").rglob("*.json"))[0]
    good_image, good_label = image.read_bytes(), label.read_bytes()
    stale = folder.with_name(folder.name + ".tmp-99999")  # left by a killed generation
    (stale / "images").mkdir(parents=True)

    image.write_bytes(good_image[: len(good_image) // 2])
    assert generate_stills(spec, tmp_path, workers=1, progress=False) == root
    assert image.read_bytes() == good_image and not stale.exists()
    assert f"{image} has {len(good_image) // 2} bytes" in capsys.readouterr().err

    edited = good_label.replace(b"1", b"2", 1)
    assert edited != good_label and len(edited) == len(good_label)
    label.write_bytes(edited)
    generate_stills(spec, tmp_path, workers=1, progress=False)
    assert label.read_bytes() == good_label
    assert f"{label} differs from its manifest" in capsys.readouterr().err

    (folder / "manifest.json").unlink()  # a folder that never finished
    generate_stills(spec, tmp_path, workers=1, progress=False)
    assert (folder / "manifest.json").is_file() and image.read_bytes() == good_image


def test_fingerprint_changes_with_generation_parameters(cache: Path) -> None:
    base = {"name": "synthetic_stills", "n_scenes": 2, "cache_dir": str(cache), "workers": 1}
    assert build_plugin("dataset", base).fingerprint() != build_plugin("dataset", {**base, "seed": 1}).fingerprint()


def test_unknown_kind_is_refused(cache: Path) -> None:
    with pytest.raises(ValueError, match="crop"):
        build_plugin("dataset", {"name": "synthetic_stills", "n_scenes": 2, "kind": "thumbnail", "cache_dir": str(cache)})


SCRIPT = """import sys
from benchbench.data.synthetic.stills import StillsSpec, generate_stills
{guard}generate_stills(StillsSpec(n_scenes=2, seed=9), sys.argv[1], workers=2, progress=False)
"""


def run_script(tmp_path: Path, guard: str) -> subprocess.CompletedProcess:
    """A user's script generating stills on two worker processes, run in a fresh interpreter."""
    script = tmp_path / "generate.py"
    script.write_text(SCRIPT.format(guard=guard))
    return subprocess.run([sys.executable, str(script), str(tmp_path / "cache")], capture_output=True, text=True,
                          timeout=300)


def test_workers_render_the_same_stills_from_a_guarded_script(tmp_path: Path) -> None:
    result = run_script(tmp_path, guard='if __name__ == "__main__":\n    ')
    assert result.returncode == 0, result.stderr
    folder = StillsSpec(n_scenes=2, seed=9).folder(tmp_path / "cache")
    in_process = generate_stills(StillsSpec(n_scenes=2, seed=9), tmp_path / "one", workers=1, progress=False)
    files = sorted(p.relative_to(folder) for p in folder.rglob("*.png"))
    assert len(files) == 10
    assert all((folder / rel).read_bytes() == (in_process / rel).read_bytes() for rel in files)


def test_a_script_without_a_main_guard_fails_with_the_fix_instead_of_hanging(tmp_path: Path) -> None:
    # each spawned worker runs the script again and asks for the folder its parent is generating
    result = run_script(tmp_path, guard="")
    assert result.returncode != 0
    assert 'if __name__ == "__main__":' in result.stderr and "worker process died" in result.stderr
    assert not list(StillsSpec(n_scenes=2, seed=9).folder(tmp_path / "cache").rglob("manifest.json"))
