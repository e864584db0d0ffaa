"""End to end: the example plugin package, pip-installed into a fresh venv, run through the Hydra runner."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from benchbench.core.registry import PIPELINE_AXES
from benchbench.run.__main__ import CONF_DIR
from benchbench.run.schema import default_choices
from support.venvs import run_benchbench

EXAMPLE = ["detector=example_edges", "tracker=example_shift", "corruption=example_roll", "refiner=none"]


def records(out: Path) -> list[dict]:
    """Every record written under an output dir."""
    return [json.loads(p.read_text()) for p in sorted((out / "records").glob("*.json"))]


def data_args(root: Path, out: Path) -> list[str]:
    """The dataset and output options every run here uses."""
    return ["dataset=labelme", f"dataset.root={root}", "dataset.split=test", f"output.dir={out}", "speed.repeats=3"]


def test_help_explains_axes_and_examples(plugin_python, tmp_path):
    result = run_benchbench(plugin_python, "--help", cwd=tmp_path)
    assert result.returncode == 0
    for word in ("-m", "Examples"):
        assert word in result.stdout
    # every axis in pipeline order, each with the plugin config.yaml runs where the command names none
    axes = [line.split() for line in result.stdout.splitlines() if line.startswith("  ") and "=NAME" in line.split()[0]]
    assert [words[0] for words in axes] == [f"{axis}=NAME" for axis in PIPELINE_AXES]
    defaults = default_choices(CONF_DIR)
    for words in axes:
        assert words[-1] == f"{', '.join(defaults[words[0].removesuffix('=NAME')])})"
    # the presets of whole pipelines, each with the first comment line of its YAML
    assert "  pipeline=paper    The paper's pipeline" in result.stdout


def test_list_shows_the_example_with_its_distribution(plugin_python, tmp_path):
    result = run_benchbench(plugin_python, cwd=tmp_path, module="benchbench.list")
    lines = {line.split()[1]: line for line in result.stdout.splitlines()[1:]}
    assert "benchbench-example-plugin" in lines["example_edges"] and "0.1.0" in lines["example_edges"]
    assert lines["example_edges"].split()[0] == "benchbench.detectors"
    assert lines["example_roll"].split()[0] == "benchbench.corruptions"
    assert lines["rule_engine"].split()[2] == "benchbench"


def test_example_plugins_run_end_to_end(plugin_python, labelme_root, tmp_path):
    out = tmp_path / "results"
    result = run_benchbench(plugin_python, *EXAMPLE, *data_args(labelme_root, out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    [record] = records(out)
    assert record["status"] == "ok"
    assert record["axes"]["detector"] == "example_edges"
    assert record["axes"]["tracker"] == "example_shift"
    assert record["axes"]["corruption"] == "example_roll"
    # the roll moves image and keypoints alike, and the edge detector finds the edges exactly
    assert record["metrics"]["bin_0_1.mean3"] == 1.0
    assert record["metrics"]["err_px_mean.mean3"] == pytest.approx(0.0)
    assert record["metrics"]["n_frames"] == 6
    assert record["metrics"]["latency_ms.p50"] > 0
    frames = pd.read_csv(out / record["artifacts"]["predictions"])
    assert set(frames["verdict"]) == {"accepted"}
    assert "bin_0_1.mean3" in result.stdout  # the summary table


def test_plugin_option_overrides_reach_the_plugin(plugin_python, labelme_root, tmp_path):
    out = tmp_path / "results"
    result = run_benchbench(plugin_python, *EXAMPLE, *data_args(labelme_root, out), "tracker.shift_x=3", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    [record] = records(out)
    assert record["config"]["tracker"]["shift_x"] == 3
    # every point now 3 px off: all in the 1-5 px bin, and the tracker's verdicts are recorded
    assert record["metrics"]["bin_1_5.mean3"] == 1.0
    frames = pd.read_csv(out / record["artifacts"]["predictions"])
    assert set(frames["verdict"]) == {"corrected"}
    assert (frames["pred_P_w_x"] - frames["raw_P_w_x"]).round(6).eq(3).all()


def test_cfg_job_prints_the_resolved_config(plugin_python, tmp_path):
    result = run_benchbench(plugin_python, *EXAMPLE, "tracker.shift_x=2", "--cfg", "job", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "shift_x: 2" in result.stdout and "name: example_edges" in result.stdout


def test_unknown_name_is_one_line_listing_names(plugin_python, tmp_path):
    result = run_benchbench(plugin_python, "detector=nope", cwd=tmp_path)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines == [lines[-1]] and "unknown detector 'nope'" in lines[-1]
    assert "example_edges" in lines[-1] and "lightpointnet" in lines[-1]
    assert "Traceback" not in result.stderr


def test_sweep_runs_the_cross_product_and_records_failures(plugin_python, labelme_root, tmp_path):
    out = tmp_path / "results"
    args = [*data_args(labelme_root, out), "detector=example_edges", "refiner=none", "-m", "tracker=example_shift,none",
            "corruption=example_roll,none"]
    result = run_benchbench(plugin_python, *args, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    done = records(out)
    assert len(done) == 4
    assert {(r["axes"]["tracker"], r["axes"]["corruption"]) for r in done} == {
        ("example_shift", "example_roll"), ("example_shift", "none"), ("none", "example_roll"), ("none", "none")
    }
    assert all(r["status"] == "ok" and r["metrics"]["bin_0_1.mean3"] == 1.0 for r in done)
    # a failing run is recorded and the others go on
    missing = tmp_path / "does_not_exist"
    result = run_benchbench(plugin_python, *EXAMPLE, *data_args(labelme_root, out), "-m",
                            f"dataset.root={labelme_root},{missing}", cwd=tmp_path)
    assert result.returncode == 1
    statuses = sorted(r["status"] for r in records(out))
    assert statuses.count("failed") == 1
    [failed] = [r for r in records(out) if r["status"] == "failed"]
    assert str(missing) in failed["error"]


def test_a_glob_sweep_over_an_axis_runs_the_plugins_it_matches(plugin_python, labelme_root, tmp_path):
    out = tmp_path / "results"
    args = [*data_args(labelme_root, out), "tracker=example_shift", "corruption=none", "-m", "detector=glob(example_*)"]
    result = run_benchbench(plugin_python, *args, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert [r["axes"]["detector"] for r in records(out)] == ["example_edges"]


def test_rerun_skips_ok_records_and_force_reruns(plugin_python, labelme_root, tmp_path):
    out = tmp_path / "results"
    args = [*EXAMPLE, *data_args(labelme_root, out)]
    assert run_benchbench(plugin_python, *args, cwd=tmp_path).returncode == 0
    [path] = sorted((out / "records").glob("*.json"))
    first = json.loads(path.read_text())["finished"]
    again = run_benchbench(plugin_python, *args, cwd=tmp_path)
    assert "skipped" in again.stdout
    assert json.loads(path.read_text())["finished"] == first
    forced = run_benchbench(plugin_python, *args, "force=true", cwd=tmp_path)
    assert forced.returncode == 0
    assert json.loads(path.read_text())["finished"] != first


@pytest.mark.slow
def test_report_tables_from_the_records(plugin_python, labelme_root, tmp_path):
    out = tmp_path / "results"
    args = [*EXAMPLE, *data_args(labelme_root, out), "-m", "tracker.shift_x=0,3"]
    assert run_benchbench(plugin_python, *args, cwd=tmp_path).returncode == 0
    report = run_benchbench(plugin_python, str(out), "--by", "detector,tracker.shift_x",
                            "--metrics", "bin_0_1.mean3,bin_1_5.mean3,implausible_rate", cwd=tmp_path,
                            module="benchbench.report")
    assert report.returncode == 0, report.stderr
    table = pd.read_csv(out / "report" / "table.csv")
    assert table["bin_0_1.mean3"].tolist() == [1.0, 0.0]
    assert table["implausible_rate"].isna().all()  # stills have no sequence: missing, not zero
    assert "–" in (out / "report" / "table.md").read_text()
    assert "\\begin{tabular}" in (out / "report" / "table.tex").read_text()
