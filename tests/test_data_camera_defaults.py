"""The paper's frame rate and scale are stated once (core/camera.py) and are what every dataset falls back to."""

from __future__ import annotations

import json
from pathlib import Path

from benchbench.core.camera import FPS, MM_PER_PX
from benchbench.core.config import build_plugin
from benchbench.data.sequence_layout import read_sequence
from benchbench.data.synthetic.sequences import SequencesSpec
from benchbench_plugins.datasets.labelme import LabelMeStills
from benchbench_plugins.datasets.synthetic_sequences import SyntheticSequences
from benchbench_plugins.datasets.video import VideoFile


def test_the_datasets_defaults_are_the_papers_camera() -> None:
    assert (FPS, MM_PER_PX) == (30.0, 0.78)
    assert LabelMeStills.Config().mm_per_px == VideoFile.Config().mm_per_px == MM_PER_PX
    assert SyntheticSequences.Config().fps == SequencesSpec().fps == FPS


def test_a_label_without_a_scale_gets_the_papers(labelme_root: Path) -> None:
    label = json.loads(next((labelme_root / "labels").rglob("*.json")).read_text())
    assert "mm_per_px" not in label
    sample = next(iter(build_plugin("dataset", {"name": "labelme", "root": str(labelme_root)})))
    assert sample.meta.mm_per_px == MM_PER_PX


def test_a_sequence_without_meta_checks_its_time_steps_at_the_papers_rate(tmp_path: Path) -> None:
    folder = tmp_path / "seq"
    folder.mkdir()
    (folder / "gt.csv").write_text("frame,time_s,x_w,y_w,x_r1,y_r1,x_r2,y_r2\n"
                                   "0,0.0,10,10,20,20,30,30\n1,1000.0,10,10,20,20,30,30\n")
    problems: list = []
    assert read_sequence(folder, problems) is None
    assert any(f"at {FPS:g} fps" in problem.reason for problem in problems), problems
