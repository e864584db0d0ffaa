"""The runner on a rendered synthetic sequence: full frames → RoI crop → baseline detector → trackers."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from support.venvs import run_benchbench

from benchbench.core.frames import frame_points

SEQUENCE = ["dataset=synthetic_sequences", "dataset.sequence=Italy_switch", "dataset.frames_limit=16",
            "detector=template_line", "speed.repeats=3"]


def test_sequence_run_crops_tracks_and_scores(tmp_path):
    out = tmp_path / "results"
    result = run_benchbench(Path(sys.executable), *SEQUENCE, f"output.dir={out}", "output.video=true",
                            "-m", "tracker=rule_engine,kalman", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    records = [json.loads(p.read_text()) for p in sorted((out / "records").glob("*.json"))]
    assert sorted(r["axes"]["tracker"] for r in records) == ["kalman", "rule_engine"]
    for record in records:
        metrics = record["metrics"]
        assert record["status"] == "ok"
        assert metrics["n_frames"] == 16
        for name in ("implausible_rate", "corrected_rate", "inherited_rate", "disp_rmse_mm", "disp_rmse_mm.raw",
                     "roi_hit_rate", "bin_0_1.mean3", "pipeline_fps", "pipeline_latency_ms", "pipeline_ms.read",
                     "pipeline_ms.infer", "n_frames@Italy_switch"):
            assert np.isfinite(metrics[name]), name
        assert metrics["roi_hit_rate"] == 1.0  # ground-truth RoI: every point inside its box
        frames = pd.read_csv(out / record["artifacts"]["predictions"])
        assert (frames["sequence"] == "Italy_switch").all() and frames["frame"].tolist() == list(range(16))
        # one RoI box for the whole sequence (calibrated on its first frame), 256×256 inside 1920×1080
        assert frames[["roi_x", "roi_y", "roi_w", "roi_h"]].drop_duplicates().shape[0] == 1
        assert (frames["roi_w"] == 256).all()
        full = frame_points(frames, "pred", full_frame=True)
        assert np.allclose(full, frames[[c for c in frames.columns if c.startswith("pred_full_")]].to_numpy().reshape(-1, 3, 2))
        assert set(frames["verdict"]) <= {"accepted", "corrected", "inherited"}
        video = out / record["artifacts"]["run_dir"] / "videos" / "Italy_switch.mp4"
        assert video.stat().st_size > 1000
