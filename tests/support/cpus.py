"""Environments that make this machine's libraries run as on an AVX2-only x86 CPU (no AVX-512, bf16 or VNNI)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

AVX2_ONLY: dict[str, str] = {
    "ONEDNN_MAX_CPU_ISA": "AVX2",  # oneDNN (PyTorch's convolutions): no AVX-512, no bf16 or AMX kernels
    "ATEN_CPU_CAPABILITY": "avx2",  # PyTorch's own vectorised kernels
    "OPENBLAS_CORETYPE": "Haswell",  # OpenBLAS's kernels of an AVX2 CPU (an AMD EPYC of the first generation picks these)
    "NPY_DISABLE_CPU_FEATURES": "AVX512F,AVX512CD,AVX512VL,AVX512BW,AVX512DQ,AVX512_SKX,AVX512_CLX,AVX512_CNL,"
                                "AVX512_ICL,AVX512_SPR,X86_V4",
    "OPENCV_CPU_DISABLE": "AVX512-SKX,AVX512-CLX,AVX512-COMMON,AVX512F",
}
"""ONNX Runtime has no such switch: its int8 path on such CPUs is covered by the weight range of the int8 models."""


def run_as_avx2_cpu(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """`python args` in a fresh process whose libraries see an AVX2-only CPU, capturing its output."""
    env = {**os.environ, **AVX2_ONLY, "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
