"""The fast path scores as PyTorch fp32: ONNX Runtime int8 on the image path, through the two-stage pipeline.

The runner's `backend=onnxruntime backend.precision=int8` against its `backend=pytorch` on the same
synthetic test stills and sequence: bin_0_1.mean3 within 1 point, the RMSE of D within 0.05 mm.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from benchbench.core.registry import get_plugin_class
from support.inprocess import run_once

DATA = {
    "stills": ["dataset=synthetic_stills", "limit=96"],
    "sequence": ["dataset=synthetic_sequences", "dataset.sequence=Italy_switch"],
}


@pytest.mark.slow
@pytest.mark.skipif(not get_plugin_class("detector", "lightpointnet").shipped_weights.is_file(),
                    reason="no trained LightPointNet weights shipped yet")
@pytest.mark.parametrize("data", list(DATA))
def test_the_fast_path_scores_as_pytorch_fp32(tmp_path: Path, data: str) -> None:
    fp32, fast = (run_once(tmp_path / name, "detector=lightpointnet", *DATA[data], *backend)
                  for name, backend in (("fp32", ["backend=pytorch"]),
                                        ("fast", ["backend=onnxruntime", "backend.precision=int8"])))
    assert fp32.status == fast.status == "ok", (fp32.error, fast.error)
    reference, measured = fp32.metrics, fast.metrics
    print(f"{data}: bin_0_1.mean3 {reference['bin_0_1.mean3']:.4f} → {measured['bin_0_1.mean3']:.4f}, "
          f"disp_rmse_mm {reference['disp_rmse_mm']:.4f} → {measured['disp_rmse_mm']:.4f}")
    assert measured["n_frames"] == reference["n_frames"]
    assert abs(measured["bin_0_1.mean3"] - reference["bin_0_1.mean3"]) <= 0.01
    assert abs(measured["disp_rmse_mm"] - reference["disp_rmse_mm"]) <= 0.05
