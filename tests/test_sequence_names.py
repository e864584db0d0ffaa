"""A sequence name from a data file, the command line or a dataset plugin never writes outside the run folder
nor reaches predictions.csv as a spreadsheet formula: the run fails naming the file or key that gave it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchbench.data.sequence_layout import GT, META
from benchbench.data.video import VideoWriter
from support.inprocess import install_plugins, run_once
from support.sequence_folders import SIZE, write_sequence


def videos_written(root: Path) -> list[Path]:
    """Every video file under `root`."""
    return sorted(root.rglob("*.mp4"))


@pytest.mark.parametrize("name", ["../../../../escaped", "=HYPERLINK(\"http://x\")", ".hidden"])
def test_a_meta_name_with_a_path_or_formula_fails_naming_meta_json(tmp_path: Path, name: str) -> None:
    folder = write_sequence(tmp_path / "data" / "seq_a", name=name)
    record = run_once(tmp_path / "work" / "results", "dataset=labelled_sequences", f"dataset.root={tmp_path / 'data'}",
                      "detector=template_line", "tracker=none", "output.video=true")
    assert record.status == "failed"
    assert f"{folder / META}: name (meta.json's, else the folder's) must be a name" in record.error, record.error
    assert repr(name) in record.error
    assert videos_written(tmp_path) == []


def test_a_corner_case_label_that_is_a_formula_fails_naming_gt_csv(tmp_path: Path) -> None:
    folder = write_sequence(tmp_path / "data" / "seq_a")
    rows = (folder / GT).read_text().splitlines()
    (folder / GT).write_text("\n".join([rows[0] + ",corner_case", *(row + ",=HYPERLINK(1)" for row in rows[1:])]) + "\n")
    record = run_once(tmp_path / "results", "dataset=labelled_sequences", f"dataset.root={tmp_path / 'data'}",
                      "detector=template_line", "tracker=none")
    assert record.status == "failed"
    assert f"{folder / GT}: corner_case must be a name" in record.error, record.error


def test_a_plain_name_writes_its_video_in_the_run_folder(tmp_path: Path) -> None:
    write_sequence(tmp_path / "data" / "seq_a", name="curve 3")
    out = tmp_path / "work" / "results"
    record = run_once(out, "dataset=labelled_sequences", f"dataset.root={tmp_path / 'data'}",
                      "detector=template_line", "tracker=none", "output.video=true")
    assert record.status == "ok", record.error
    assert videos_written(tmp_path) == [out / "run" / "videos" / "curve 3.mp4"]


def test_a_video_sequence_name_with_a_path_fails_naming_the_key(tmp_path: Path) -> None:
    writer = VideoWriter(tmp_path / "clip.avi", 25.0, (SIZE, SIZE))
    for _ in range(2):
        writer.write(np.zeros((SIZE, SIZE, 3), np.uint8))
    writer.close()
    record = run_once(tmp_path / "work" / "results", "dataset=video", f"dataset.path={tmp_path / 'clip.avi'}",
                      "dataset.sequence=../../escaped", "roi=fixed", "detector=template_line", "tracker=none",
                      "output.video=true")
    assert record.status == "failed"
    assert "dataset.sequence: the sequence's name must be a name" in record.error, record.error
    assert videos_written(tmp_path) == []


PLUGIN = """
import numpy as np
from benchbench.core.contracts import Dataset, Sample, SampleMeta


class Escaping(Dataset):
    # a dataset plugin naming its sequence with a path
    def __len__(self):
        return 2

    def __iter__(self):
        for k in range(2):
            yield Sample(image=np.zeros((256, 256, 3), np.uint8),
                         keypoints=np.array([[70, 160], [120, 160], [180, 160]], np.float32),
                         meta=SampleMeta(source="planted", mm_per_px=0.5, sequence="../../escaped", frame=k,
                                         time_s=k / 25, fps=25.0))
"""


def test_a_dataset_plugins_sequence_name_with_a_path_writes_no_video(tmp_path: Path,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    install_plugins(tmp_path, monkeypatch, "escaping_plugins", PLUGIN, {"benchbench.datasets": {"escaping": "Escaping"}},
                    distribution="escaping-plugins")
    record = run_once(tmp_path / "work" / "results", "dataset=escaping", "detector=template_line", "tracker=none",
                      "output.video=true")
    assert record.status == "failed"
    assert record.error.startswith("ContractViolation: dataset 'escaping' (escaping-plugins 0.1.0) on planted: "
                                      "sequence must be a name"), record.error
    assert videos_written(tmp_path) == []
