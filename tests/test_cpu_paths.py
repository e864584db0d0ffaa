"""The paths of a CPU without AVX-512, bf16 or VNNI, run here with the libraries told the CPU lacks them:
bf16 is refused as unavailable with its reason, training falls back to fp32, and the stills are the same data."""

from __future__ import annotations

import json
from pathlib import Path

from support.cpus import run_as_avx2_cpu

SUPPORT = Path(__file__).parent / "support"


def test_bf16_on_a_cpu_without_bf16_is_an_unavailable_record_with_its_reason(labelme_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    result = run_as_avx2_cpu("-m", "benchbench", "backend=pytorch", "backend.precision=bf16", "dataset=labelme",
                             f"dataset.root={labelme_root}", "dataset.split=test", "limit=2", "speed.enabled=false",
                             f"output.dir={out}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    (record,) = [json.loads(p.read_text()) for p in (out / "records").glob("*.json")]
    assert record["status"] == "unavailable"
    assert "no bf16 support" in record["error"]


def test_training_on_a_cpu_without_bf16_runs_in_fp32_and_says_so(tmp_path: Path) -> None:
    result = run_as_avx2_cpu("-c", "from benchbench.nn.cpu import training_bf16; print(training_bf16(True, 'train'))",
                             cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"
    assert "training in fp32: this CPU has no bf16 kernels" in result.stderr


def test_an_avx2_cpu_renders_the_reference_stills(tmp_path: Path) -> None:
    # scene 2's scale label differed in its last digits between OpenBLAS's Haswell and SkylakeX kernels
    result = run_as_avx2_cpu(str(SUPPORT / "stills_hashes.py"), str(tmp_path / "stills"), "2", "5", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert json.loads(result.stdout) == []
