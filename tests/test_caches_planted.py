"""Caches are trusted only as far as their own records of what they hold: an ONNX model of other weights put
under a network's export name is exported again, one under an int8 model's name quantised again, and a file planted in a generated folder is never read."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import onnx
import pytest

from benchbench.core.config import build_plugin
from benchbench.data.cache import MANIFEST, cached_folder, manifest_problem
from benchbench.deploy.export import export_onnx
from support.tiny_detectors import tiny_detector


@pytest.fixture(autouse=True)
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Every test uses its own cache folder."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("BENCHBENCH_CACHE", str(folder))
    return folder


def test_an_export_of_other_weights_under_a_networks_name_is_exported_again() -> None:
    detector, other = tiny_detector(seed=0), tiny_detector(seed=1)
    target = export_onnx(detector.network())
    shutil.copyfile(export_onnx(other.network()), target)  # a valid model, of other weights, under the right name
    ort = build_plugin("backend", {"name": "onnxruntime"})
    images = np.random.default_rng(0).integers(0, 256, (2, 256, 256, 3), dtype=np.uint8)
    inputs = detector.preprocess(images)
    reference = build_plugin("backend", {"name": "pytorch"}).prepare(detector)(inputs)
    assert np.abs(ort.prepare(detector)(inputs) - reference).max() < 1e-3
    assert np.abs(ort.prepare(other)(other.preprocess(images)) - reference).max() > 1e-2  # the planted model differed


def test_a_model_planted_under_an_int8_name_is_quantised_again(labelme_root: Path) -> None:
    detector = tiny_detector(seed=2)
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 2}
    int8 = build_plugin("backend", {"name": "onnxruntime", "precision": "int8", "int8": {"calibration": calibration}})
    target = int8.prepare(detector).model
    fp32 = build_plugin("backend", {"name": "onnxruntime"}).prepare(detector).model
    shutil.copyfile(fp32, target)  # a valid model under the int8 name, as anyone who can write the cache can put it
    assert "QuantizeLinear" not in {node.op_type for node in onnx.load(str(target)).graph.node}
    assert int8.prepare(detector).model == target
    assert "QuantizeLinear" in {node.op_type for node in onnx.load(str(target)).graph.node}


def fill(folder: Path) -> dict:
    """A generated folder of two files."""
    (folder / "labels").mkdir()
    for stem in ("a", "b"):
        (folder / "labels" / f"{stem}.json").write_text(json.dumps({"stem": stem}))
    return {"count": 2}


def test_a_file_planted_in_a_generated_folder_is_named_and_the_folder_made_again(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    final = cached_folder(tmp_path / "set", fill)
    planted = final / "labels" / "planted.json"
    planted.write_text(json.dumps({"stem": "planted"}))
    assert manifest_problem(final) == f"{final} holds files its {MANIFEST} does not list: labels/planted.json"
    assert cached_folder(final, fill) == final
    assert not planted.exists() and manifest_problem(final) is None
    assert f"generating {final} again: {final} holds files its {MANIFEST} does not list" in capsys.readouterr().err
