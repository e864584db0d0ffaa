"""Synthetic sequences (plans, ground truth, corner cases, files) and the readers of users' sequences and videos."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from benchbench.core.config import build_plugin
from benchbench.core.problems import BadInputError
from benchbench.data.sequence_layout import GT, META, scan_sequences
from benchbench.data.synthetic.render import render
from benchbench.data.synthetic.sequences import SEQUENCES, SequencesSpec, plan_sequence
from benchbench.data.video import VideoWriter
from benchbench.core.keypoints import displacement_mm


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cache")


def _config(cache: Path, **extra) -> dict:
    return {"name": "synthetic_sequences", "sequence": "Italy_switch", "frames_limit": 6, "cache_dir": str(cache),
            "workers": 1, **extra}


def test_frame_counts_follow_the_paper() -> None:
    tenth = {name: SequencesSpec().frames(name) for name in SEQUENCES}
    assert tenth == {"Lithuania_forward_straight": 500, "Lithuania_backward_straight": 800, "Italy_curve": 259,
                     "Italy_switch": 49, "Italy_straight": 402, "Italy2_highspeed": 1408}
    assert SequencesSpec(length_scale=1.0).frames("Italy2_highspeed") == 14082
    assert SequencesSpec(frames_limit=7).frames("Italy_curve") == 7


def test_displacement_oscillates_inside_the_clearance() -> None:
    plan = plan_sequence(SequencesSpec(), "Italy2_highspeed")
    dx = plan.motion.wheel_dx
    assert dx.max() < plan.params.wheel.clearance and dx.min() > -7.0 and dx.std() > 0.5
    detrended = dx - np.convolve(dx, np.ones(61) / 61, mode="same")
    spectrum = np.abs(np.fft.rfft(detrended[60:-60]))
    freqs = np.fft.rfftfreq(len(detrended) - 120, 1 / plan.spec.fps)
    assert 0.4 <= freqs[np.argmax(spectrum)] <= 3.2
    assert 60.0 <= plan.motion.speed_kmh.min() and plan.motion.speed_kmh.max() <= 100.0


def test_pixel_displacement_follows_the_true_one() -> None:
    plan = plan_sequence(SequencesSpec(frames_limit=60), "Lithuania_forward_straight")
    frames = range(0, 60, 6)
    from_pixels = np.array([displacement_mm(plan.keypoints(i), plan.mm_per_px) for i in frames])
    truth = np.array([plan.displacement_mm(i) for i in frames])
    np.testing.assert_allclose(from_pixels - from_pixels[0], truth - truth[0], atol=0.6)


def test_the_wheel_point_moves_p_w_and_d_alone() -> None:
    """wheel_point=inner_face: the same frames and RoI; P_w and D 7 mm over on the inner face, ΔD the same."""
    tip = plan_sequence(SequencesSpec(frames_limit=12), "Italy_curve")
    inner = plan_sequence(SequencesSpec(frames_limit=12, wheel_point="inner_face"), "Italy_curve")
    assert inner.roi_box == tip.roi_box
    np.testing.assert_array_equal(inner.render(5), tip.render(5))
    for i in (0, 6, 11):
        assert inner.displacement_mm(i) == pytest.approx(tip.displacement_mm(i) - 7.0)
        np.testing.assert_array_equal(inner.keypoints(i)[1:], tip.keypoints(i)[1:])
        assert displacement_mm(inner.keypoints(i), inner.mm_per_px) == pytest.approx(inner.displacement_mm(i), abs=2.5)


def test_motion_blur_grows_with_speed() -> None:
    fast = plan_sequence(SequencesSpec(frames_limit=30), "Italy2_highspeed")
    slow = plan_sequence(SequencesSpec(frames_limit=30), "Italy_curve")
    assert fast.motion.blur_mm.min() > 5 * slow.motion.blur_mm.max()
    scene = fast.scene(fast.params.background)
    sharp_pose, blurred_pose = fast.pose(0), fast.pose(0)
    sharp_pose.blur_mm = 0.0
    y = int(fast.roi_box[1] + 300)
    # smooth first: the sensor noise (the same in both) would dominate the Laplacian
    sharpness = [cv2.Laplacian(cv2.GaussianBlur(cv2.cvtColor(render(scene, p)[y:], cv2.COLOR_RGB2GRAY).astype(np.float32),
                                                (0, 0), 1.5), cv2.CV_32F).var() for p in (sharp_pose, blurred_pose)]
    assert sharpness[1] < 0.8 * sharpness[0]


def test_corner_cases_are_marked_and_change_the_scene() -> None:
    for name, condition in SEQUENCES.items():
        plan = plan_sequence(SequencesSpec(), name)
        assert [iv.label for iv in plan.intervals] == list(condition.corner_cases)
        for iv in plan.intervals:
            assert 0 <= iv.start < iv.end <= plan.frames
            assert plan.corner_case(iv.start) == iv.label and plan.corner_case(iv.end - 1) == iv.label
    plan = plan_sequence(SequencesSpec(), "Italy_switch")
    zone = plan.intervals[0]
    assert plan.background(zone.start) == "switch" and plan.background(0) == "ballast_wood"


def test_vegetation_occludes_the_points_in_its_interval() -> None:
    plan = plan_sequence(SequencesSpec(), "Lithuania_forward_straight")
    interval = next(iv for iv in plan.intervals if iv.label == "vegetation_occlusion")
    scene = plan.scene(plan.params.background)
    covered = 0
    for frame in range(interval.start, interval.end, max(1, (interval.end - interval.start) // 6)):
        x, y = np.round(plan.keypoints(frame)[0]).astype(int)
        with_weeds = render(scene, plan.pose(frame))[y - 6:y + 7, x - 6:x + 7].astype(int)
        without = render(scene, plan.pose(frame, with_occluders=False))[y - 6:y + 7, x - 6:x + 7].astype(int)
        covered += np.abs(with_weeds - without).mean() > 10
    assert covered >= 1


@pytest.mark.parametrize("fmt", ["video", "png"])
def test_generated_sequence_reads_back(cache: Path, fmt: str) -> None:
    dataset = build_plugin("dataset", _config(cache, format=fmt))
    samples = list(dataset)
    assert len(dataset) == len(samples) == 6
    assert [s.meta.frame for s in samples] == list(range(6))
    first = samples[0]
    assert first.image.shape == (1080, 1920, 3) and first.meta.sequence == "Italy_switch"
    assert first.meta.fps == 30.0 and first.meta.time_s == 0.0 and samples[1].meta.time_s == 1 / 30
    x, y, w, h = first.meta.roi_box
    assert ((first.keypoints >= [x, y]) & (first.keypoints < [x + w, y + h])).all()
    folder = dataset.records[0].folder
    meta = json.loads((folder / META).read_text())
    assert {"fps", "mm_per_px", "roi_box", "speed_kmh", "corner_cases"} <= set(meta)
    crops = list(build_plugin("dataset", _config(cache, format=fmt, kind="crop")))
    assert crops[0].image.shape == (256, 256, 3)
    np.testing.assert_allclose(crops[0].keypoints, first.keypoints - [x, y], atol=1e-4)
    np.testing.assert_array_equal(crops[0].image, first.image[y:y + 256, x:x + 256])
    # a second build reuses the files
    stamp = (folder / GT).stat().st_mtime_ns
    build_plugin("dataset", _config(cache, format=fmt))
    assert (folder / GT).stat().st_mtime_ns == stamp


def test_labelled_sequences_reads_the_written_layout(cache: Path) -> None:
    dataset = build_plugin("dataset", _config(cache))
    root = dataset.records[0].folder.parent
    again = build_plugin("dataset", {"name": "labelled_sequences", "root": str(root), "sequence": "Italy_switch"})
    a, b = list(dataset), list(again)
    assert len(a) == len(b)
    np.testing.assert_array_equal(a[3].keypoints, b[3].keypoints)
    np.testing.assert_array_equal(a[3].image, b[3].image)
    assert b[3].meta.mm_per_px == a[3].meta.mm_per_px


def test_unknown_sequence_lists_the_names(cache: Path) -> None:
    with pytest.raises(ValueError, match="Italy2_highspeed"):
        build_plugin("dataset", _config(cache, sequence="Germany"))


def test_every_bad_sequence_folder_is_reported_at_once(cache: Path, tmp_path: Path) -> None:
    good = build_plugin("dataset", _config(cache)).records[0].folder
    for name in ("no_meta", "bad_columns", "garbage_video", "short_gt", "no_frames"):
        shutil.copytree(good, tmp_path / name)
    (tmp_path / "no_meta" / META).unlink()
    (tmp_path / "bad_columns" / GT).write_text("frame,x_w\n0,1\n")
    (tmp_path / "garbage_video" / "video.mp4").write_bytes(b"this is not a video")
    lines = (tmp_path / "short_gt" / GT).read_text().splitlines()
    (tmp_path / "short_gt" / GT).write_text("\n".join(lines[:-2]) + "\n")
    (tmp_path / "no_frames" / "video.mp4").unlink()
    with pytest.raises(BadInputError) as caught:
        scan_sequences(tmp_path)
    reasons = {str(p.path.relative_to(tmp_path)): p.reason for p in caught.value.problems}
    assert set(reasons) == {"no_meta/meta.json", "bad_columns/gt.csv", "garbage_video/video.mp4", "short_gt/gt.csv",
                            "no_frames"}
    assert "missing" in reasons["no_meta/meta.json"] and "y_w" in reasons["bad_columns/gt.csv"]
    assert "video" in reasons["garbage_video/video.mp4"] and "frames" in reasons["short_gt/gt.csv"]


def _video(path: Path, frames: int = 5) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    written = [np.full((120, 160, 3), rng.integers(0, 255, 3), dtype=np.uint8) for _ in range(frames)]
    writer = VideoWriter(path, 25.0, (160, 120))
    for frame in written:
        writer.write(frame)
    writer.close()
    return written


def test_video_plugin_reads_frames_with_meta(tmp_path: Path) -> None:
    written = _video(tmp_path / "run.avi")
    (tmp_path / "run.json").write_text(json.dumps({"mm_per_px": 0.7, "roi_box": [10, 20, 64, 64]}))
    dataset = build_plugin("dataset", {"name": "video", "path": str(tmp_path / "run.avi"), "meta": str(tmp_path / "run.json")})
    samples = list(dataset)
    assert len(samples) == len(dataset) == 5
    assert samples[0].keypoints is None and samples[0].meta.sequence == "run"
    assert samples[0].meta.mm_per_px == 0.7 and samples[0].meta.roi_box == (10, 20, 64, 64)
    assert samples[0].meta.fps == pytest.approx(25.0) and samples[2].meta.time_s == pytest.approx(2 / 25)
    assert np.abs(samples[2].image.astype(int) - written[2]).mean() < 8


def test_video_plugin_reports_what_is_wrong(tmp_path: Path) -> None:
    (tmp_path / "broken.mp4").write_bytes(b"\x00" * 100)
    (tmp_path / "bad.json").write_text("{oops")
    with pytest.raises(BadInputError) as caught:
        build_plugin("dataset", {"name": "video", "path": str(tmp_path / "broken.mp4"), "meta": str(tmp_path / "bad.json")})
    names = {p.path.name for p in caught.value.problems}
    assert names == {"broken.mp4", "bad.json"}
    with pytest.raises(BadInputError, match="no such file"):
        build_plugin("dataset", {"name": "video", "path": str(tmp_path / "missing.mp4")})
