"""docs/model-zoo.md is what `python -m benchbench.report.zoo results` writes from the committed records."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from benchbench.report.zoo import main

REPO = Path(__file__).resolve().parents[1]
PAGE = REPO / "docs" / "model-zoo.md"


def test_the_committed_page_is_what_the_command_writes(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(REPO)  # the command as the page gives it, from the repository's root
    out = tmp_path / "model-zoo.md"
    assert main(["results", "--out", str(out)]) == 0
    assert out.read_text() == PAGE.read_text(), "docs/model-zoo.md is stale: rerun the command its first lines give"


@pytest.mark.slow
def test_the_command_prints_the_page(tmp_path: Path) -> None:
    result = subprocess.run([sys.executable, "-m", "benchbench.report.zoo", "results"], cwd=REPO,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout == PAGE.read_text()


def test_every_detector_has_its_weights_size_accuracy_and_speed() -> None:
    page = PAGE.read_text()
    sections = {part.split("\n", 1)[0]: part for part in page.split("\n## ")[1:]}
    assert set(sections) == {"blazepose", "lightpointnet", "lightpointnet_clean", "lightpointnet_skip", "poseresnet", "receptionnet",
                             "template_line"}
    shipped = REPO / "plugins" / "detectors" / "weights" / "lightpointnet.pt"
    assert f"`plugins/detectors/weights/lightpointnet.pt` ({shipped.stat().st_size / 1e6:.1f} MB)" \
        in sections["lightpointnet"]
    assert "not shipped" in sections["poseresnet"] and "none (no network)" in sections["template_line"]
    for name, section in sections.items():
        assert "| D gain raw |" in section and "mean3 0–1 px (%)" in section, name
    assert "| onnxruntime | int8" in sections["lightpointnet"]  # FPS per backend
    assert "parameters: 2.86 M; multiply-adds per 256×256 image: 1.43 G" in sections["lightpointnet"]


def test_no_records_is_one_line(tmp_path: Path, capsys) -> None:
    (tmp_path / "records").mkdir()
    assert main([str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("benchbench.report.zoo: ")
