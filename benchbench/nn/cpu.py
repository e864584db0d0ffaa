"""What this CPU can run fast: bf16 kernels in oneDNN."""

from __future__ import annotations

import sys

import torch


def bf16_supported() -> bool:
    """True where oneDNN has bf16 kernels for this CPU (avx512_bf16 or AMX)."""
    return bool(torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported())


def training_bf16(requested: bool, program: str) -> bool:
    """Whether training autocasts to bf16: where asked for and the CPU has bf16 kernels (emulated bf16 is many
    times slower than fp32), saying so on stderr where it falls back."""
    if requested and not bf16_supported():
        print(f"{program}: training in fp32: this CPU has no bf16 kernels (avx512_bf16 or AMX)", file=sys.stderr)
        return False
    return requested
