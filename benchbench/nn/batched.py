"""The one batched predictor: network inputs through a torch forward in batches, in inference mode, to N×3×2 points.

The learned detector's predict, the pytorch backend and the detector training's validation all run
their networks through `predict_batched`, so that batching, device, memory layout and precision are
handled in one place.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch


def predict_batched(
    forward: Callable[[torch.Tensor], torch.Tensor],
    inputs: np.ndarray,
    batch_size: int | None = None,
    prepare: Callable[[np.ndarray], np.ndarray] | None = None,
    device: str = "cpu",
    memory_format: torch.memory_format = torch.contiguous_format,
    bf16: bool = False,
) -> np.ndarray:
    """float32 N×3×2 points of `inputs` through `forward`, `batch_size` at a time (None: all at once).

    `prepare` maps a batch of inputs to the network's input (uint8 crops to normalised float32 N×3×H×W, say);
    without it the inputs are the network's input. A float input is laid out in `memory_format`; a uint8 one
    (crops for a network that takes images) is passed as it is. `bf16` runs under bf16 autocast.
    """
    size = batch_size or max(len(inputs), 1)
    out = []
    with torch.inference_mode(), torch.autocast(torch.device(device).type, dtype=torch.bfloat16, enabled=bf16):
        for start in range(0, len(inputs), size):
            chunk = inputs[start : start + size]
            out.append(forward(as_tensor(prepare(chunk) if prepare else chunk, device, memory_format)).float().cpu().numpy())
    return np.concatenate(out).astype(np.float32, copy=False) if out else np.zeros((0, 3, 2), np.float32)


def as_tensor(batch: np.ndarray, device: str, memory_format: torch.memory_format) -> torch.Tensor:
    """One batch as a tensor on `device`: uint8 as it is, anything else as float32 in `memory_format`."""
    if batch.dtype == np.uint8:
        return torch.from_numpy(np.ascontiguousarray(batch)).to(device)
    tensor = torch.from_numpy(np.ascontiguousarray(batch, dtype=np.float32)).to(device)
    return tensor.contiguous(memory_format=memory_format)
