"""benchbench as an installed package: a wheel in a fresh venv runs from any folder, and its console script."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from support.venvs import REPO, make_venv, run_benchbench

# what a fresh venv must not see of this environment: the editable benchbench under test
HIDE = ("benchbench", "__editable__")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
                    "--wheel-dir", str(out), str(REPO)], check=True)
    (path,) = out.glob("benchbench-*.whl")
    return path


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_venv(tmp_path_factory.mktemp("venv") / "v", wheel, hide=HIDE)


def test_the_wheel_carries_the_configs_and_the_shipped_weights(wheel: Path) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    for name in ("benchbench_conf/config.yaml", "benchbench_conf/experiment/fig9.yaml",
                 "benchbench_plugins/detectors/weights/lightpointnet.pt",
                 "benchbench_plugins/detectors/weights/receptionnet.pt", "benchbench/core/contracts.py"):
        assert name in names, name
    assert any(n.startswith("benchbench_reference/") and n.endswith(".json") for n in names)  # the reference records
    assert not any(n.startswith(("tests/", "cache/", "results/")) for n in names)


def test_an_installed_wheel_runs_outside_the_repository(installed: Path, labelme_root: Path, tmp_path: Path) -> None:
    where = subprocess.run([str(installed), "-c", "import benchbench, benchbench_plugins; print(benchbench.__file__)"],
                           capture_output=True, text=True, check=True, cwd=tmp_path).stdout
    assert str(installed.parents[1]) in where and str(REPO) not in where
    out = tmp_path / "results"
    result = run_benchbench(installed, "dataset=labelme", f"dataset.root={labelme_root}", "detector=lightpointnet",
                            "tracker=none", "speed.enabled=false", f"output.dir={out}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    (path,) = (out / "records").glob("*.json")
    record = json.loads(path.read_text())
    assert record["status"] == "ok" and record["metrics"]["n_frames"] == 6
    # the shipped weights were found next to the installed plugin module
    assert record["fingerprints"]["detector"]


def test_the_console_script_runs_like_python_m_benchbench(installed: Path, tmp_path: Path) -> None:
    script = installed.parent / "benchbench"
    help_text = subprocess.run([str(script), "--help"], capture_output=True, text=True, cwd=tmp_path, check=True).stdout
    assert "experiment=fig9" in help_text and "detector=NAME" in help_text
    listing = subprocess.run([str(script), "list"], capture_output=True, text=True, cwd=tmp_path)
    assert listing.returncode == 0 and "lightpointnet" in listing.stdout
    completion = subprocess.run([str(script), "-sc", "install=bash"], capture_output=True, text=True, cwd=tmp_path)
    assert completion.returncode == 0 and "complete" in completion.stdout
