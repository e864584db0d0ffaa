"""The plausibility rules of the paper's rule engine (Tab. 3) and the rule engine they drive.

The rules are pure functions of two consecutive frames' points (the previous frame's output and
the current detection), the sequence's reference, the scale (mm_per_px) and the time step. They
are used by the `rule_engine` and `kalman` trackers and by the implausibility metric, which replays
the rule engine on the raw detections (the paper's Tab. 4 counts what the rule engine rejects).

Points here are three (x, y) pairs in pixels, rows P_w, P_r1, P_r2, as nested Python lists
(`ndarray.tolist()`): a frame update must stay in the microseconds, and scalar arithmetic on
lists is several times faster than on small numpy arrays.

Readings of Tab. 3 that the table leaves open:
- TH1 = 5 mm, TH0 = 10 mm (the text swaps the names): for rules 1–3 an indicator above TH1 has the
  frame corrected (mean of the previous and current points), above TH0 rejected (the previous
  points are inherited). Rules 4 and 5 have TH0 only.
- Rules 1 and 2 are written σ = 1/3 · sqrt(Σ (Δy_i)²), the factor outside the root; implemented
  as written, which is 1/√3 times the RMSE the text names (so the rules are √3 more lenient).
- Rule 1's y_ref is per point: the calibration's reference points, else the first frame's.
- Rule 3's indicator is written as the rail-head width |x_r1 − x_r2| itself, which is ~70 mm and
  would always exceed 10 mm; what "should remain constant" means is its change against the
  reference width, which is what is checked.
- Rule 4's "remain unchanged" cannot hold exactly for sub-pixel detections: a rail point moving
  less than `rule4_deadband_mm` counts as unchanged, or jitter alone would fire it on about half
  of all frames.
- Rule 5: Tab. 3 writes ΔD = |x_w,t − x_w,t−1| (the wheel point alone) while the text and the
  name ΔD mean the displacement D = x_w − x_r1; `rule5_signal` picks either ("displacement" by
  default). Its bound 0.5 · a_ymax · Δt² has no velocity term; Δt is the frame interval.
- Re-acquisition (not in the paper): rules 2, 4 and 5 compare with the previous output, which
  stays put while frames are inherited; if the true D moved on meanwhile (a long occlusion, a
  real jump) every later detection would break rule 5 and the engine would never recover. So when
  `reacquire_frames` detections in a row are rejected by those relative rules only, yet are
  plausible among themselves (each passes all rules against the one before it), the last is taken
  as a new start (verdict accepted, marked "reacquired"). An isolated outlier never forms such a
  chain; the absolute rules 1 and 3 still reject.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

from benchbench.core.camera import FPS
from benchbench.core.contracts import VERDICTS
from benchbench.core.problems import ConfigProblem, raise_if_any
from benchbench.core.ranges import at_least, found, one_of, positive, positive_range

RULES: tuple[str, ...] = ("rule1", "rule2", "rule3", "rule4", "rule5")
RELATIVE_RULES: frozenset[str] = frozenset({"rule2", "rule4", "rule5"})
"""Rules that compare with the previous frame (the others compare with the reference)."""
NONFINITE = "nonfinite"
"""What a frame whose detection holds NaN or inf is marked with (it is rejected, not a rule)."""
REACQUIRED = "reacquired"
"""What a frame is marked with when it restarts tracking after a chain of rejections (see the module doc)."""
RULE5_SIGNALS: tuple[str, ...] = ("displacement", "wheel")

Points = Sequence[Sequence[float]]
"""Three (x, y) pairs in pixels: P_w, P_r1, P_r2."""


@dataclass
class PlausibilityConfig:
    """Thresholds of the rules of Tab. 3 (in mm and m/s², converted to pixels through mm_per_px)."""

    th1_mm: float = 5.0
    """Rules 1–3: above this the frame is corrected (mean of previous and current points)."""
    th0_mm: float = 10.0
    """Rules 1–3: above this the frame is rejected (points inherited from the previous frame)."""
    a_ymax_m_s2: float = 18.0
    """Rule 5: maximal lateral acceleration of the wheel; 18 m/s² bounds a 30 fps step to 10 mm (= TH0)."""
    rule4_deadband_mm: float = 2.0
    """Rule 4: a rail point moving less than this counts as unchanged (the paper's ~2 mm uncertainty)."""
    rule5_signal: str = "displacement"
    """Rule 5 on D = x_w − x_r1 ("displacement", the text) or on x_w alone ("wheel", Tab. 3's formula)."""
    rules: list[str] = field(default_factory=lambda: list(RULES))
    """The rules that are checked (an ablation leaves some out)."""
    reacquire_frames: int = 3
    """Rejected detections in a row, plausible among themselves, after which tracking restarts (0: never)."""

    def check(self) -> list[ConfigProblem]:
        """Thresholds positive with th1_mm <= th0_mm, known rules and rule-5 signal."""
        unknown = sorted(set(self.rules) - set(RULES))
        return positive_range("th1_mm", self.th1_mm, "th0_mm", self.th0_mm) + found(
            positive("a_ymax_m_s2", self.a_ymax_m_s2),
            at_least("rule4_deadband_mm", self.rule4_deadband_mm, 0),
            one_of("rule5_signal", self.rule5_signal, RULE5_SIGNALS),
            ConfigProblem("rules", list(self.rules), "rules among " + ", ".join(RULES)) if unknown else None,
            at_least("reacquire_frames", self.reacquire_frames, 0, integer=True),
        )


@dataclass(frozen=True)
class Reference:
    """What rules 1 and 3 compare with: each point's y and the rail-head width, in pixels."""

    y: tuple[float, float, float]
    width: float

    @classmethod
    def of(cls, points: Points) -> "Reference":
        """The reference a set of points defines (a calibration's, or a sequence's first frame)."""
        return cls(y=(points[0][1], points[1][1], points[2][1]), width=abs(points[1][0] - points[2][0]))


@dataclass(frozen=True)
class RuleCheck:
    """Which rules a detection breaks: between TH1 and TH0 (`corrected`), beyond TH0 (`rejected`).

    `notes` are marks that do not change the verdict (REACQUIRED).
    """

    corrected: tuple[str, ...] = ()
    rejected: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def verdict(self) -> str:
        """inherited if any rule breaks TH0, else corrected if any breaks TH1, else accepted."""
        return VERDICTS[2] if self.rejected else VERDICTS[1] if self.corrected else VERDICTS[0]

    @property
    def fired(self) -> tuple[str, ...]:
        """Every rule that fired, in rule order, then the notes."""
        return tuple(sorted(self.corrected + self.rejected)) + self.notes


ACCEPTED = RuleCheck()
NONFINITE_CHECK = RuleCheck(rejected=(NONFINITE,))
REACQUIRED_CHECK = RuleCheck(notes=(REACQUIRED,))


def sigma_y(points: Points, y_ref: Sequence[float]) -> float:
    """Rule 1 indicator in px: 1/3 · sqrt(Σ (y_i − y_ref,i)²), as Tab. 3 writes it."""
    return math.sqrt(sum((points[i][1] - y_ref[i]) ** 2 for i in range(3))) / 3.0


def sigma_yt(previous: Points, points: Points) -> float:
    """Rule 2 indicator in px: 1/3 · sqrt(Σ (y_i,t − y_i,t−1)²), as Tab. 3 writes it."""
    return math.sqrt(sum((points[i][1] - previous[i][1]) ** 2 for i in range(3))) / 3.0


def width_change(points: Points, width_ref: float) -> float:
    """Rule 3 indicator in px: how far the rail-head width |x_r1 − x_r2| is from the reference width."""
    return abs(abs(points[1][0] - points[2][0]) - width_ref)


def rails_opposed(previous: Points, points: Points, deadband_px: float) -> bool:
    """Rule 4 fires: the two rail points moved in opposite lateral directions (beyond the dead band)."""
    move_r1 = points[1][0] - previous[1][0]
    move_r2 = points[2][0] - previous[2][0]
    return abs(move_r1) > deadband_px and abs(move_r2) > deadband_px and move_r1 * move_r2 < 0.0


def lateral_step(previous: Points, points: Points, signal: str) -> float:
    """Rule 5 indicator in px: |ΔD| between the frames, of D = x_w − x_r1 or of x_w alone."""
    if signal == "wheel":
        return abs(points[0][0] - previous[0][0])
    return abs((points[0][0] - points[1][0]) - (previous[0][0] - previous[1][0]))


def lateral_step_bound_mm(a_ymax_m_s2: float, dt_s: float) -> float:
    """Rule 5 threshold in mm: 0.5 · a_ymax · Δt²."""
    return 0.5 * a_ymax_m_s2 * dt_s * dt_s * 1000.0


def is_finite(points: Points) -> bool:
    """True if all six coordinates are finite numbers."""
    return all(math.isfinite(v) for pair in points for v in pair)


class Rules:
    """The enabled rules of one config, checked on a detection against the previous frame's points."""

    def __init__(self, config: PlausibilityConfig) -> None:
        # the metrics replay the rules on a bare PlausibilityConfig, which no build_plugin has checked
        raise_if_any(config.check())
        self.config = config
        self.enabled = tuple(rule in config.rules for rule in RULES)

    def check(self, previous: Points, points: Points, reference: Reference, mm_per_px: float, dt_s: float) -> RuleCheck:
        """Which rules `points` breaks, given the previous frame's points Δt = dt_s seconds before."""
        cfg = self.config
        on1, on2, on3, on4, on5 = self.enabled
        corrected: list[str] = []
        rejected: list[str] = []
        for on, rule, value_px in (
            (on1, "rule1", sigma_y(points, reference.y) if on1 else 0.0),
            (on2, "rule2", sigma_yt(previous, points) if on2 else 0.0),
            (on3, "rule3", width_change(points, reference.width) if on3 else 0.0),
        ):
            if on:
                value_mm = value_px * mm_per_px
                if value_mm > cfg.th0_mm:
                    rejected.append(rule)
                elif value_mm > cfg.th1_mm:
                    corrected.append(rule)
        if on4 and rails_opposed(previous, points, cfg.rule4_deadband_mm / mm_per_px):
            rejected.append("rule4")
        if on5 and lateral_step(previous, points, cfg.rule5_signal) * mm_per_px > lateral_step_bound_mm(cfg.a_ymax_m_s2, dt_s):
            rejected.append("rule5")
        if not corrected and not rejected:
            return ACCEPTED
        return RuleCheck(corrected=tuple(corrected), rejected=tuple(rejected))


class Reacquisition:
    """Counts rejected detections in a row that break only relative rules yet are plausible among themselves."""

    def __init__(self, rules: Rules) -> None:
        self.rules = rules
        self.frames = rules.config.reacquire_frames
        self.reset()

    def reset(self) -> None:
        """Forget the chain and the last detection."""
        self.chain = 0
        self.last: Points | None = None

    def used(self, detection: Points) -> None:
        """A detection was used: no chain, and it is the one the next is compared with."""
        self.chain = 0
        self.last = detection

    def rejected(self, detection: Points, check: RuleCheck, reference: Reference, mm_per_px: float, dt_s: float) -> bool:
        """Record a rejected detection; True if it completes a chain and so restarts tracking."""
        relative_only = bool(check.rejected) and all(rule in RELATIVE_RULES for rule in check.rejected)
        if self.frames <= 0 or not relative_only:
            self.chain = 0
            self.last = None if NONFINITE in check.rejected else detection
            return False
        follows = self.last is not None and not self.rules.check(self.last, detection, reference, mm_per_px, dt_s).rejected
        self.chain = self.chain + 1 if follows else 1
        self.last = detection
        if self.chain >= self.frames:
            self.chain = 0
            return True
        return False


def check_scale(mm_per_px: float, fps: float) -> None:
    """Refuse a calibration whose scale or frame rate is not positive (every threshold depends on them)."""
    if not (mm_per_px > 0 and fps > 0):
        raise ValueError(f"mm_per_px and fps must be positive, got {mm_per_px}, {fps}")


def frame_interval(t: float, t_previous: float | None, fps: float) -> float:
    """Seconds since the previous frame: from the time stamps where they increase, else 1/fps."""
    if t_previous is not None and math.isfinite(t) and t > t_previous:
        return t - t_previous
    return 1.0 / fps


class RuleEngine:
    """The paper's rule engine on point lists: reset per sequence, then one step per frame.

    The rules compare a detection with the previous frame's output; a chain of rejected but
    mutually plausible detections restarts tracking (Reacquisition).
    """

    def __init__(self, config: PlausibilityConfig) -> None:
        self.rules = Rules(config)
        self.reacquisition = Reacquisition(self.rules)
        self.reset(1.0, FPS)

    def reset(self, mm_per_px: float, fps: float) -> None:
        """Start a sequence; its first finite frame becomes the reference."""
        check_scale(mm_per_px, fps)
        self.mm_per_px = mm_per_px
        self.fps = fps
        self.reference: Reference | None = None
        self.previous: list[list[float]] | None = None
        self.t_previous: float | None = None
        self.reacquisition.reset()

    def step(self, points: list[list[float]], t: float) -> tuple[list[list[float]], RuleCheck]:
        """The output points of one frame and the rules its detection broke."""
        interval = frame_interval(t, self.t_previous, self.fps)
        self.t_previous = t
        if self.previous is None:
            if not is_finite(points):
                return points, NONFINITE_CHECK
            if self.reference is None:
                self.reference = Reference.of(points)
            self.previous = points
            self.reacquisition.used(points)
            return points, ACCEPTED
        check = NONFINITE_CHECK if not is_finite(points) else self.rules.check(
            self.previous, points, self.reference, self.mm_per_px, interval
        )
        if check.rejected:
            if not self.reacquisition.rejected(points, check, self.reference, self.mm_per_px, interval):
                return self.previous, check
            self.previous = points
            return points, REACQUIRED_CHECK
        self.reacquisition.used(points)
        if check.corrected:
            previous = self.previous
            points = [[(previous[i][0] + points[i][0]) * 0.5, (previous[i][1] + points[i][1]) * 0.5] for i in range(3)]
        self.previous = points
        return points, check
