"""Stills with tall weeds in front of the points (dataset.weeds_share): the sequences' vegetation occlusion on stills."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchbench.core.config import build_plugin

N_SCENES = 8


def stills(cache: Path, **options: object) -> list:
    """The training split of a small synthetic_stills set."""
    config = {"name": "synthetic_stills", "n_scenes": N_SCENES, "split": "train", "cache_dir": str(cache), "workers": 1}
    return list(build_plugin("dataset", {**config, **options}))


def test_weeds_cover_some_scenes_and_leave_the_rest_and_the_truth_unchanged(tmp_path: Path) -> None:
    plain, weedy = stills(tmp_path), stills(tmp_path, weeds_share=0.5)
    assert [Path(s.meta.source).name for s in plain] == [Path(s.meta.source).name for s in weedy]
    np.testing.assert_array_equal(np.stack([s.keypoints for s in plain]), np.stack([s.keypoints for s in weedy]))
    covered = np.array(["weeds" in s.meta.extra for s in weedy])
    assert covered.any() and not covered.all()
    for a, b, weeds in zip(plain, weedy, covered):
        changed = np.abs(a.image.astype(np.int16) - b.image.astype(np.int16)).max(axis=-1) > 8
        if not weeds:
            assert not changed.any()
            continue
        # green blades in front of the points: the pixels around them change
        x, y = np.round(b.keypoints.mean(axis=0)).astype(int)
        near = changed[max(0, y - 60):y + 60, max(0, x - 80):x + 80]
        assert near.mean() > 0.01


def test_swing_sets_keep_a_scenes_weeds_at_every_position(tmp_path: Path) -> None:
    weedy = stills(tmp_path, weeds_share=1.0, swing_shifts=2)
    assert {s.meta.extra["weeds"] >= 1 for s in weedy} == {True}
    for first, second in zip(weedy[::2], weedy[1::2]):
        assert first.meta.group == second.meta.group
        assert first.meta.extra["weeds"] == second.meta.extra["weeds"]


def test_a_share_outside_0_to_1_is_refused_by_name() -> None:
    with pytest.raises(Exception, match="weeds_share"):
        build_plugin("dataset", {"name": "synthetic_stills", "weeds_share": 1.5})
