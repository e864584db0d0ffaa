"""The `kalman` tracker: it follows real lateral motion, gates faults, and beats the rule engine on jitter."""

from __future__ import annotations

import numpy as np
import pytest

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Calibration
from benchbench.core.keypoints import displacement_mm
from support.planted_trajectories import MM_PER_PX, Planted, detector_faults, plant, track

FPS = 30.0
STILL = np.array([[100.0, 120.0], [80.0, 128.0], [170.0, 128.0]])


def tracker(name: str = "kalman", **overrides):
    """A tracker built through the registry."""
    return build_plugin("tracker", {"name": name, **overrides})


def tracked_displacement(t, detections: np.ndarray) -> tuple[np.ndarray, list[str], list[tuple[str, ...]]]:
    """D in mm of a tracker's output over (N, 3, 2) detections, with verdicts and fired rules."""
    t.reset(Calibration(mm_per_px=MM_PER_PX, fps=FPS))
    steps = [t.update(p.astype(np.float32), k / FPS) for k, p in enumerate(detections)]
    return displacement_mm(np.stack([s.points for s in steps]), MM_PER_PX), [s.verdict for s in steps], [s.fired_rules for s in steps]


def step_trajectory(step_mm: float, n: int = 160, at: int = 100, jitter_px: float = 0.8, seed: int = 1):
    """The still wheel whose D steps by step_mm at frame `at`: truth and jittered detections."""
    truth = np.repeat(STILL[None], n, axis=0)
    truth[at:, 0, 0] += step_mm / MM_PER_PX
    return truth, truth + np.random.default_rng(seed).normal(0.0, jitter_px, truth.shape)


@pytest.mark.parametrize("step_mm, frames", [(3.0, 2), (5.0, 2), (8.0, 3), (12.0, 3), (20.0, 3)])
def test_step_response_follows_a_real_lateral_step(step_mm, frames):
    """The mean response over jitter draws reaches and holds the new level `frames` after the step.

    Steps beyond the innovation gate (~4 mm after steady tracking) or rule 5's 10 mm bound are
    held for a frame or two until they persist (the gate's persistence, the rules' re-acquisition
    chain), then followed.
    """
    at = 100
    responses = []
    for seed in range(16):
        truth, detections = step_trajectory(step_mm, at=at, seed=seed)
        d, _, _ = tracked_displacement(tracker(), detections)
        responses.append(d - displacement_mm(truth[0], MM_PER_PX))
    response = np.mean(responses, axis=0) / step_mm
    print(f"step {step_mm} mm, mean response frames {at}..{at + 6}:", np.round(response[at : at + 7], 2))
    assert np.all(np.abs(response[:at] * step_mm) < 0.5)
    assert np.all((response[at + frames :] > 0.85) & (response[at + frames :] < 1.2))


def test_ramp_is_followed_without_lag():
    n = 120
    truth = np.repeat(STILL[None], n, axis=0)
    truth[:, 0, 0] += np.clip(np.arange(n) - 30, 0, 60) * (1.0 / MM_PER_PX)  # 30 mm/s for 2 s
    detections = truth + np.random.default_rng(2).normal(0.0, 0.8, truth.shape)
    d, _, _ = tracked_displacement(tracker(), detections)
    error = d - displacement_mm(truth, MM_PER_PX)
    assert abs(np.mean(error[45:90])) < 0.3  # no systematic lag while moving
    assert np.max(np.abs(error[35:])) < 2.0


def test_rmse_gain_over_the_rule_engine_on_planted_trajectories():
    rmse = {name: [] for name in ("none", "rule_engine", "kalman")}
    for seed in range(3):
        planted = plant(seed=seed)
        d_true = displacement_mm(planted.truth, MM_PER_PX)
        for name in rmse:
            points, _, _ = track(tracker(name), planted)
            rmse[name].append(np.sqrt(np.mean((displacement_mm(points, MM_PER_PX) - d_true) ** 2)))
    mean = {name: float(np.mean(values)) for name, values in rmse.items()}
    print("planted D RMSE (mm):", {name: round(value, 3) for name, value in mean.items()})
    assert mean["rule_engine"] < 0.6 * mean["none"]
    # three 8-frame occlusions per 900 frames, through which no tracker sees, cap the gain here
    assert mean["kalman"] <= 0.85 * mean["rule_engine"]


def synthetic_motion() -> list[tuple[np.ndarray, list[str], float, float]]:
    """The true points, corner-case labels, mm_per_px and fps of the six synthetic sequences (not rendered)."""
    from benchbench.data.synthetic.sequences import SEQUENCES, SequencesSpec, plan_sequence

    spec = SequencesSpec()
    out = []
    for name in SEQUENCES:
        plan = plan_sequence(spec, name)
        truth = np.stack([plan.keypoints(k) for k in range(plan.frames)]).astype(np.float64)
        out.append((truth, [plan.corner_case(k) or "" for k in range(plan.frames)], plan.mm_per_px, spec.fps))
    return out


def test_rmse_gain_on_the_synthetic_sequences_motion():
    """The six synthetic sequences' true motion (hunting 0.5–3 Hz, drift, bounce) with planted detector faults.

    corner_loss 0.2 loses P_w and P_r1 on a fifth of the corner-case frames, 12% of all frames
    implausible (near the top of Tab. 4's LightPointNet range, 1–10%); 0.6 gives 29%.
    """
    motion = synthetic_motion()
    ratios = {}
    for loss in (0.2, 0.6):
        errors = {"rule_engine": [], "kalman": []}
        for k, (truth, corner, mm_per_px, fps) in enumerate(motion):
            detection = detector_faults(truth, corner, np.random.default_rng(100 + k), corner_loss=loss)
            planted = Planted(truth, detection, np.arange(len(truth)) / fps, corner, mm_per_px, fps)
            for name in errors:
                points, _, _ = track(tracker(name), planted)
                errors[name].append(displacement_mm(points, mm_per_px) - displacement_mm(truth, mm_per_px))
        rmse = {name: float(np.sqrt(np.mean(np.concatenate(e) ** 2))) for name, e in errors.items()}
        ratios[loss] = rmse["kalman"] / rmse["rule_engine"]
        print(f"synthetic motion, corner_loss {loss}: D RMSE (mm)", {n: round(v, 3) for n, v in rmse.items()}, f"ratio {ratios[loss]:.2f}")
    assert ratios[0.2] <= 0.8 and ratios[0.6] <= 0.8


def test_rmse_gain_on_pure_jitter():
    planted = plant(seed=4, outlier_rate=0.0, bursts=0)
    d_true = displacement_mm(planted.truth, MM_PER_PX)
    errors = {}
    for name in ("rule_engine", "kalman"):
        points, verdicts, _ = track(tracker(name), planted)
        errors[name] = np.sqrt(np.mean((displacement_mm(points, MM_PER_PX) - d_true) ** 2))
    assert errors["kalman"] < 0.8 * errors["rule_engine"]


def test_rules_gate_the_update():
    truth, detections = step_trajectory(0.0, n=40, jitter_px=0.3)
    detections[20, 0, 0] += 20.0  # ΔD = 15.6 mm: rule 5, not used
    detections[30, 2, 0] += 8.0  # rail-head width + 6.2 mm: rule 3 between TH1 and TH0
    d, verdicts, fired = tracked_displacement(tracker(), detections)
    assert (verdicts[20], fired[20]) == ("inherited", ("rule5",))
    assert (verdicts[30], fired[30]) == ("corrected", ("rule3",))
    assert abs(d[20] - displacement_mm(truth[20], MM_PER_PX)) < 1.0


def test_innovation_gate_catches_an_outlier_under_th0():
    truth, detections = step_trajectory(0.0, n=40, jitter_px=0.3)
    detections[20, 0, 0] += 10.0  # 7.8 mm: within rule 5's 10 mm bound, far outside the filter's spread
    d, verdicts, fired = tracked_displacement(tracker(meas_sigma_mm=0.5), detections)
    assert (verdicts[20], fired[20]) == ("inherited", ("gate",))
    assert abs(d[20] - displacement_mm(truth[20], MM_PER_PX)) < 1.0
    _, verdicts, _ = tracked_displacement(tracker(meas_sigma_mm=0.5, gate_sigma=0.0), detections)
    assert verdicts[20] == "accepted"


def test_coasting_velocity_must_fade():
    with pytest.raises(ValueError, match="coast_velocity_keep"):
        tracker(coast_velocity_keep=1.0)


def test_first_frame_and_nonfinite():
    truth, detections = step_trajectory(0.0, n=20)
    detections[10] = np.nan
    t = tracker()
    t.reset(Calibration(mm_per_px=MM_PER_PX, fps=FPS))
    first = t.update(detections[0].astype(np.float32), 0.0)
    assert first.verdict == "accepted"
    np.testing.assert_allclose(first.points, detections[0], atol=1e-4)
    _, verdicts, fired = tracked_displacement(t, detections)
    assert (verdicts[10], fired[10]) == ("inherited", ("nonfinite",))
    assert verdicts[11] == "accepted"
