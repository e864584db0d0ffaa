"""Config values outside their meaning fail the run before anything is built, one line naming each key, its
value and what is expected: detector, template_line, RoI and video options, batch sizes past any memory, an
option no plugin has (a typo), and a sweep's glob matching no plugin."""

from __future__ import annotations

from pathlib import Path

import pytest

from support.inprocess import run_once


@pytest.mark.parametrize("overrides, said", [
    (["detector.batch_size=0"], "detector.batch_size=0: expected an integer in 1..4096"),
    (["detector.batch_size=-3"], "detector.batch_size=-3: expected an integer in 1..4096"),
    (["detector.device=gpu"], "detector.device='gpu': expected cpu, cuda, cuda:N, mps or xpu[:N]"),
    (["+detector.wieghts=my.pt"], "detector.wieghts='my.pt': expected an option of detector 'lightpointnet_skip': name, weights"),
    (["batch_size=100000000"], "batch_size=100000000: expected an integer in 1..4096"),
    (["speed.batch=100000000"], "speed.batch=100000000: expected an integer in 1..4096"),
    (["detector=template_line", "detector.blur_ksize=4"], "detector.blur_ksize=4: expected an odd integer (1: no blur)"),
    (["detector=template_line", "detector.canny_low=100"], "detector.canny_high=90.0: expected a number >= canny_low (100.0)"),
    (["roi=yolov3_tiny", "roi.nms_iou=2"], "roi.nms_iou=2.0: expected a number in 0..1"),
    (["roi=fixed", "roi.box=[0,0,0,256]"], "roi.box=[0, 0, 0, 256]: expected [x, y, w, h], integers, x, y >= 0, w, h >= 1"),
    (["roi=ground_truth", "roi.crop_size=0"], "roi.crop_size=0: expected an integer >= 1"),
    (["backend=onnxruntime", "backend.precision=fp16"], "backend.precision='fp16': expected one of 'fp32', 'int8'"),
    (["backend=onnxruntime", "backend.graph_optimization=max"], "backend.graph_optimization='max': expected one of"),
    (["dataset=video", "dataset.path=x.mp4", "dataset.frames_limit=-1"], "dataset.frames_limit=-1: expected an integer >= 0"),
])
def test_a_value_outside_its_meaning_fails_the_run_naming_it(tmp_path: Path, overrides: list[str], said: str) -> None:
    record = run_once(tmp_path / "results", *overrides)
    assert record.status == "failed"
    assert record.error.startswith("ConfigError: ") and said in record.error, record.error
    assert "\n" not in record.error


def test_a_glob_matching_no_plugin_is_one_line(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    from benchbench.run.__main__ import main

    monkeypatch.setattr("sys.argv", ["benchbench", "-m", "detector=glob(nothing*)"])
    assert main() == 2
    assert capsys.readouterr().err.strip().startswith(
        "benchbench: detector=glob(nothing*): the glob matches no detector; available: blazepose, ")
