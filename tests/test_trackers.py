"""The rule engine (Tab. 3) and the `none` tracker: planted faults of each kind, verdicts and fired rules."""

from __future__ import annotations

import math

import numpy as np
import pytest
from omegaconf import OmegaConf

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Calibration, VERDICTS
from benchbench.core.plausibility import (
    PlausibilityConfig,
    Reference,
    lateral_step_bound_mm,
    sigma_y,
    sigma_yt,
)
from benchbench.core.registry import get_plugin_class

MM = 0.78
FPS = 30.0
STILL = np.array([[100.0, 120.0], [80.0, 128.0], [170.0, 128.0]])
"""P_w, P_r1, P_r2 of a wheel at rest: D = 20 px = 15.6 mm, rail head 90 px wide."""


def rule_engine(**overrides):
    """A rule_engine tracker built through the registry, as the runner builds it."""
    return build_plugin("tracker", {"name": "rule_engine", **overrides})


def run(tracker, frames, fps: float = FPS):
    """Feed (N, 3, 2) detections; the list of TrackSteps."""
    tracker.reset(Calibration(mm_per_px=MM, fps=fps))
    return [tracker.update(np.asarray(p, dtype=np.float32), k / fps) for k, p in enumerate(frames)]


def steady(n: int = 20, jitter_px: float = 0.3, seed: int = 0) -> np.ndarray:
    """n frames of the still wheel with small detector jitter."""
    return STILL + np.random.default_rng(seed).normal(0.0, jitter_px, (n, 3, 2))


def with_fault(frames: np.ndarray, k: int, point: int, axis: int, px: float) -> np.ndarray:
    """A copy with one coordinate of frame k moved by px."""
    faulty = frames.copy()
    faulty[k, point, axis] += px
    return faulty


def test_plugins_are_found_and_configurable():
    assert get_plugin_class("tracker", "rule_engine").__name__ == "RuleEngineTracker"
    assert get_plugin_class("tracker", "none").__name__ == "NoTracker"
    node = OmegaConf.structured(get_plugin_class("tracker", "rule_engine").Config)
    assert node.th1_mm == 5.0 and node.th0_mm == 10.0
    tracker = rule_engine(th0_mm=12.0, rules=["rule1", "rule5"])
    assert tracker.config.th0_mm == 12.0 and tracker.config.rules == ["rule1", "rule5"]


def test_bad_configs_are_refused():
    with pytest.raises(ValueError, match="rules among rule1"):
        rule_engine(rules=["rule6"])
    with pytest.raises(ValueError, match="th1_mm"):
        rule_engine(th1_mm=12.0, th0_mm=10.0)
    with pytest.raises(ValueError, match="rule5_signal"):
        rule_engine(rule5_signal="rail")
    for name in ("rule_engine", "kalman"):
        with pytest.raises(ValueError, match="mm_per_px and fps must be positive"):
            build_plugin("tracker", {"name": name}).reset(Calibration(mm_per_px=0.0))


def test_jittered_still_wheel_is_all_accepted_unchanged():
    frames = steady(200)
    steps = run(rule_engine(), frames)
    assert [s.verdict for s in steps] == ["accepted"] * 200
    assert all(s.fired_rules == () for s in steps)
    np.testing.assert_allclose(np.stack([s.points for s in steps]), frames, atol=1e-4)


def test_indicators_are_as_tab3_writes_them():
    moved = STILL + [[0, 6.0], [0, 6.0], [0, 6.0]]
    # 1/3 · sqrt(3 · 6²) = 2√3 ≈ 3.46 px, i.e. 1/√3 of the RMSE (6 px) the text names.
    assert sigma_y(moved.tolist(), Reference.of(STILL.tolist()).y) == pytest.approx(2.0 * math.sqrt(3.0))
    assert sigma_yt(STILL.tolist(), moved.tolist()) == pytest.approx(2.0 * math.sqrt(3.0))
    assert lateral_step_bound_mm(18.0, 1.0 / 30.0) == pytest.approx(10.0)


def test_rule1_drift_away_from_the_reference_is_corrected_then_inherited():
    # All three y drift by 0.3 px per frame: rule 2 (frame to frame) stays quiet, rule 1 grows.
    drift = np.zeros((80, 3, 2))
    drift[:, :, 1] = 0.3 * np.arange(80)[:, None]
    frames = STILL + drift
    steps = run(rule_engine(), frames)
    y_ref = STILL[:, 1].tolist()
    for frame, step in zip(frames[1:], steps[1:]):
        indicator_mm = sigma_y(frame.tolist(), y_ref) * MM
        if indicator_mm > 10.0:
            assert (step.verdict, step.fired_rules[:1]) == ("inherited", ("rule1",))
        elif indicator_mm > 5.0:
            assert (step.verdict, step.fired_rules) == ("corrected", ("rule1",))
        else:
            assert (step.verdict, step.fired_rules) == ("accepted", ())
    verdicts = [s.verdict for s in steps]
    assert "corrected" in verdicts and verdicts[-1] == "inherited"


def test_the_first_finite_detection_after_a_reset_is_rule1s_y_ref():
    tracker = rule_engine()
    shifted = steady(5) + np.array([0, 40.0], dtype=np.float32)
    run(tracker, shifted)
    # a new sequence forgets the old reference: the shifted wheel is the reference of its own sequence
    steps = run(tracker, shifted)
    assert all(s.verdict == "accepted" for s in steps)
    # within one sequence a wheel 40 px off its first detection breaks rule 1 on every frame
    steps = run(tracker, np.concatenate([steady(1), shifted]))
    assert all(s.verdict == "inherited" and "rule1" in s.fired_rules for s in steps[1:])


def test_rule2_jump_between_frames():
    frames = steady()
    jumped = frames.copy()
    jumped[10, :, 1] += 15.0  # σ_yt = 15/√3 px = 6.8 mm: corrected
    steps = run(rule_engine(rules=["rule2", "rule3", "rule4", "rule5"]), jumped)
    assert (steps[10].verdict, steps[10].fired_rules) == ("corrected", ("rule2",))
    np.testing.assert_allclose(steps[10].points, (steps[9].points + jumped[10]) / 2, atol=1e-4)
    # with rule 1 on as well, the same jump breaks the reference too
    steps = run(rule_engine(), jumped)
    assert (steps[10].verdict, steps[10].fired_rules) == ("corrected", ("rule1", "rule2"))
    jumped[10, :, 1] += 15.0  # 30 px: σ = 13.5 mm, beyond TH0
    steps = run(rule_engine(), jumped)
    assert (steps[10].verdict, steps[10].fired_rules) == ("inherited", ("rule1", "rule2"))
    np.testing.assert_array_equal(steps[10].points, steps[9].points)
    assert steps[11].verdict == "accepted"  # compared with the last plausible frame, not the jump


def test_wheel_bounce_moves_only_the_wheel_point():
    bounced = with_fault(steady(), 10, 0, 1, 25.0)  # y_w + 25 px: σ = 25/3 px = 6.5 mm
    steps = run(rule_engine(), bounced)
    assert (steps[10].verdict, steps[10].fired_rules) == ("corrected", ("rule1", "rule2"))


def test_rule3_rail_head_width():
    steps = run(rule_engine(), with_fault(steady(), 10, 2, 0, 8.0))  # width + 6.2 mm
    assert (steps[10].verdict, steps[10].fired_rules) == ("corrected", ("rule3",))
    steps = run(rule_engine(), with_fault(steady(), 10, 2, 0, 15.0))  # width + 11.7 mm
    assert (steps[10].verdict, steps[10].fired_rules) == ("inherited", ("rule3",))
    assert steps[11].verdict == "accepted"


def test_rule4_rail_points_moving_apart():
    frames = steady(jitter_px=0.1)
    frames[10, 1, 0] -= 3.0  # 2.3 mm each way: beyond the 2 mm dead band, width only +4.7 mm
    frames[10, 2, 0] += 3.0
    steps = run(rule_engine(), frames)
    assert (steps[10].verdict, steps[10].fired_rules) == ("inherited", ("rule4",))
    steps = run(rule_engine(rule4_deadband_mm=3.0), frames)
    assert steps[10].verdict == "accepted"


def test_rule4_quiet_when_the_rail_moves_as_a_whole():
    frames = steady(jitter_px=0.1)
    frames[10:, :, 0] += 4.0  # the whole scene shifts 3.1 mm: D unchanged, both rail points one way
    steps = run(rule_engine(), frames)
    assert [s.verdict for s in steps] == ["accepted"] * len(frames)


def test_rule5_wheel_step_bound_from_a_ymax_and_fps():
    frames = with_fault(steady(jitter_px=0.1), 10, 0, 0, 15.0)  # ΔD = 11.7 mm > 10 mm at 30 fps
    steps = run(rule_engine(), frames)
    assert (steps[10].verdict, steps[10].fired_rules) == ("inherited", ("rule5",))
    assert steps[11].verdict == "accepted"
    assert run(rule_engine(a_ymax_m_s2=40.0), frames)[10].verdict == "accepted"  # bound 22 mm
    small = with_fault(steady(jitter_px=0.1), 10, 0, 0, 5.0)  # 3.9 mm
    assert run(rule_engine(), small)[10].verdict == "accepted"
    assert run(rule_engine(), small, fps=60.0)[10].fired_rules == ("rule5",)  # bound 2.5 mm at 60 fps


def test_rule5_signal_displacement_or_wheel_alone():
    frames = steady(jitter_px=0.1)
    frames[10:, 1:, 0] -= 15.0  # the rail moves 11.7 mm under a still wheel: D jumps, x_w does not
    assert run(rule_engine(), frames)[10].fired_rules == ("rule5",)
    assert run(rule_engine(rule5_signal="wheel"), frames)[10].verdict == "accepted"


def test_real_jump_is_reacquired_after_a_plausible_chain():
    frames = steady(jitter_px=0.1)
    frames[10:, 0, 0] += 15.0  # D jumps by 11.7 mm and stays: rule 5 against the held output
    steps = run(rule_engine(), frames)
    assert [(s.verdict, s.fired_rules) for s in steps[10:12]] == [("inherited", ("rule5",))] * 2
    # frames 10, 11, 12 are plausible among themselves: the third restarts tracking
    assert (steps[12].verdict, steps[12].fired_rules) == ("accepted", ("reacquired",))
    np.testing.assert_allclose(steps[12].points, frames[12], atol=1e-4)
    assert [s.verdict for s in steps[13:]] == ["accepted"] * (len(frames) - 13)
    locked = run(rule_engine(reacquire_frames=0), frames)
    assert [s.verdict for s in locked[10:]] == ["inherited"] * (len(frames) - 10)


def test_outliers_that_do_not_persist_are_not_reacquired():
    frames = steady(jitter_px=0.1)
    frames[10:12, 0, 0] += 15.0  # two consistent outlier frames, then back
    steps = run(rule_engine(), frames)
    assert [s.verdict for s in steps[10:12]] == ["inherited"] * 2
    assert [s.verdict for s in steps[12:]] == ["accepted"] * (len(frames) - 12)
    assert all(s.fired_rules == () for s in steps[12:])


def test_nonfinite_detection_inherits():
    frames = steady()
    frames[10, 0, 0] = np.nan
    steps = run(rule_engine(), frames)
    assert (steps[10].verdict, steps[10].fired_rules) == ("inherited", ("nonfinite",))
    np.testing.assert_array_equal(steps[10].points, steps[9].points)
    assert steps[11].verdict == "accepted"


def test_reset_forgets_the_previous_sequence():
    tracker = rule_engine()
    run(tracker, steady())
    far = steady() + [[0, 60.0], [0, 60.0], [0, 60.0]]
    assert [s.verdict for s in run(tracker, far)] == ["accepted"] * len(far)


def test_every_verdict_is_a_contract_verdict_on_a_planted_sequence():
    from support.planted_trajectories import plant, track

    points, verdicts, fired = track(rule_engine(), plant(n=600, seed=3))
    assert set(verdicts) <= set(VERDICTS) and {"accepted", "corrected", "inherited"} == set(verdicts)
    assert points.shape == (600, 3, 2) and points.dtype == np.float32
    assert all((v == "accepted") == (f == ()) for v, f in zip(verdicts, fired))


def test_none_tracker_accepts_everything():
    frames = with_fault(steady(), 10, 0, 0, 60.0)
    steps = run(build_plugin("tracker", {"name": "none"}), frames)
    assert all(s.verdict == "accepted" and s.fired_rules == () for s in steps)
    np.testing.assert_allclose(np.stack([s.points for s in steps]), frames, atol=1e-4)


def test_plausibility_config_defaults_match_the_paper():
    cfg = PlausibilityConfig()
    assert (cfg.th1_mm, cfg.th0_mm) == (5.0, 10.0)
    assert lateral_step_bound_mm(cfg.a_ymax_m_s2, 1.0 / 30.0) == pytest.approx(cfg.th0_mm)
