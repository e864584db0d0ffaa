"""ONNX Runtime int8 on an emulated AVX2 CPU without VNNI (qemu-x86_64 -cpu EPYC, the first AMD EPYC): the
default 7-bit weights give this CPU's points there, where 8-bit weights saturate and move them."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchbench.core.config import build_plugin
from support.tiny_detectors import tiny_detector

QEMU = shutil.which("qemu-x86_64")
EMULATED = Path(__file__).parent / "support" / "ort_emulated.py"


@pytest.mark.slow
@pytest.mark.skipif(QEMU is None, reason="qemu-x86_64 is not installed (apt-get install qemu-user)")
def test_int8_points_on_an_avx2_cpu_without_vnni_are_this_cpus(labelme_root: Path, tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("BENCHBENCH_CACHE", str(tmp_path / "cache"))
    detector = tiny_detector(seed=5)
    test_split = build_plugin("dataset", {"name": "labelme", "root": str(labelme_root), "split": "test"})
    inputs = np.ascontiguousarray(detector.preprocess(np.stack([sample.image for sample in test_split])))
    np.save(tmp_path / "inputs.npy", inputs)
    calibration = {"dataset": {"name": "labelme", "root": str(labelme_root), "split": "train"}, "images": 4}
    here = {}
    for reduce_range in (True, False):
        predict = build_plugin("backend", {"name": "onnxruntime", "precision": "int8",
                                           "int8": {"reduce_range": reduce_range, "calibration": calibration}}).prepare(detector)
        here[predict.model] = predict(inputs)
    result = subprocess.run([QEMU, "-cpu", "EPYC", sys.executable, str(EMULATED),
                             str(tmp_path / "inputs.npy"), *map(str, here)], capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-2000:]
    seven_bit, eight_bit = (np.abs(np.load(f"{model}.npy") - points).max() for model, points in here.items())
    assert seven_bit < 0.01
    assert eight_bit > 1.0  # the emulated CPU saturates as a real one does: the test can tell
