"""The classical baseline (Sect. 4.3, ref. [32]): wheel flange by template matching, rail head edges by lines.

P_w: normalised cross-correlation (cv2.matchTemplate) of the RoI with a template of the wheel
flange, refined to sub-pixel by a parabola through the peak. P_r1, P_r2: Canny edges and
cv2.HoughLinesP in a window around each edge's expected place; of the segments with the expected
direction and brightness step (both learned at calibration), the one crossing the "cross-section
line" (through the expected place, in the direction P_w → P_r2: the three points lie in one
cross-section of wheel and rail) nearest to the expected place is refitted to its edge pixels
(cv2.fitLine), and the point is where that line crosses the cross-section line. Expected places are taken relative to P_w
(wheel and rail move together in the camera of the bogie frame).

Calibration:
- stills: `fit(samples)` with labelled training samples (the runner calls it with the `fit_split`
  split): the template is the mean of the normalised flange patches, the expected offsets of the
  rail points from P_w and their brightness steps are averaged, and the mean residual of the
  detector on those samples is removed (systematic offset of edge vs. label).
- sequences: `begin_sequence(first_samples)` (crops of a sequence's first frames; the runner
  should call it once per sequence, after cropping): as in [32], where the sequence's first frame
  is labelled its labels stand for the manual selection of template and lines; else the frame is
  located with the fitted still template and the template is cut from it. Until the next
  begin_sequence every frame is searched near the previous frame's points (windows of
  `track_*_px`), falling back to the whole RoI when the match is weak. Stills (meta.sequence
  None) never start a sequence, so each still is detected on its own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Sequence

import cv2
import numpy as np

from benchbench.core.config import build_plugin
from benchbench.core.contracts import Detector, PluginConfig, Sample
from benchbench.core.crop import crop_sample
from benchbench.core.keypoints import CROP_SIZE
from benchbench.core.problems import ConfigProblem
from benchbench.core.ranges import at_least, between, found, positive_range
from benchbench_plugins.detectors.frame_track import FrameTrack


def to_gray(image: np.ndarray) -> np.ndarray:
    """RGB uint8 -> float32 grey."""
    return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32)


def normalised(patch: np.ndarray) -> np.ndarray:
    """Zero mean, unit standard deviation (a flat patch stays zero)."""
    std = float(patch.std())
    return (patch - patch.mean()) / std if std > 1e-6 else np.zeros_like(patch)


def parabola_peak(left: float, centre: float, right: float) -> float:
    """Sub-sample offset in [-0.5, 0.5] of the peak of a parabola through three samples."""
    denom = left - 2 * centre + right
    return float(np.clip(0.5 * (left - right) / denom, -0.5, 0.5)) if denom < 0 else 0.0


def as_crop(sample: Sample, size: int) -> Sample:
    """A labelled sample as the size×size RoI crop the detector sees: a full frame cut where roi=ground_truth cuts it."""
    if sample.image.shape[:2] == (size, size):
        return sample
    return crop_sample(sample, build_plugin("roi", {"name": "ground_truth", "crop_size": size}))[0]


@dataclass
class _Reference:
    """What calibration gives: the template and the geometry of the rail points relative to P_w."""

    template: np.ndarray
    offsets: np.ndarray
    """(2, 2): P_r1 − P_w and P_r2 − P_w."""
    cross: np.ndarray
    """(2,): unit vector from P_w towards P_r2, the direction of the cross-section line."""
    edge_dirs: np.ndarray
    """(2, 2): unit direction of the rail edge at P_r1 and P_r2 (NaN: not known, any steep line)."""
    steps: np.ndarray
    """(2,): sign of the brightness step along `cross` at P_r1, P_r2."""
    bias: np.ndarray = field(default_factory=lambda: np.zeros((3, 2)))
    """(3, 2): median (detected − labelled), subtracted from detections."""


@dataclass
class _Views:
    """One grey RoI with what the edge search needs: Canny edges and gradients."""

    gray: np.ndarray
    edges: np.ndarray
    gx: np.ndarray
    gy: np.ndarray


def unit(v: np.ndarray) -> np.ndarray:
    """v / |v| (NaN for a zero vector)."""
    n = float(np.hypot(*v))
    return v / n if n > 1e-9 else np.full(2, np.nan)


def mean_direction(directions: list[np.ndarray]) -> np.ndarray:
    """Mean of undirected unit vectors (doubled-angle average); NaN if there are none."""
    good = [d for d in directions if np.isfinite(d).all()]
    if not good:
        return np.full(2, np.nan)
    angles = np.array([np.arctan2(d[1], d[0]) for d in good])
    mean = 0.5 * np.arctan2(np.sin(2 * angles).mean(), np.cos(2 * angles).mean())
    return np.array([np.cos(mean), np.sin(mean)])


def intersect(p: np.ndarray, d: np.ndarray, q: np.ndarray, u: np.ndarray) -> np.ndarray | None:
    """Crossing of the lines p + t·d and q + s·u, None if (nearly) parallel."""
    det = -d[0] * u[1] + u[0] * d[1]
    if abs(det) < 1e-6:
        return None
    r = q - p
    t = (-r[0] * u[1] + u[0] * r[1]) / det
    return p + t * d


class TemplateLineDetector(Detector):
    """Template matching for P_w, line detection for P_r1/P_r2; a Detector with no network."""

    input_size: ClassVar[tuple[int, int]] = (CROP_SIZE, CROP_SIZE)
    """The runner crops full frames to this RoI size."""
    fit_split: ClassVar[str] = "train"
    """The runner calls fit() with this split's samples before predicting."""

    @dataclass
    class Config(PluginConfig):
        template_size: int = 40
        """Side of the square flange template, px."""
        template_above: float = 0.75
        """Share of the template above P_w: mostly wheel, little of the rail, which moves against it."""
        blur_ksize: int = 5
        """Gaussian blur before Canny and gradients (odd; 1 = none)."""
        stretch_percentile: float = 1.0
        """Grey levels are stretched from this percentile to its complement before Canny (0: off)."""
        canny_low: float = 30.0
        canny_high: float = 90.0
        hough_threshold: int = 20
        hough_min_length: int = 20
        hough_max_gap: int = 8
        edge_angle_tol_deg: float = 25.0
        """Largest angle between a segment and the calibrated rail edge direction."""
        edge_window_px: int = 40
        """Stills: how far from its expected place an edge's crossing may lie."""
        edge_window_scale: float = 2.5
        """Lines are looked for in a window this much larger than the distance a crossing may lie
        from the expected place: near the wheel an edge may be hidden, so it is taken from further
        along and extended."""
        calib_edge_px: float = 8.0
        """Calibration: the line nearest a labelled rail point within this distance is its edge."""
        refit_px: float = 2.0
        """Edge pixels this close to the chosen segment are refitted to a line."""
        track_wheel_px: int = 12
        """Sequences: the template is searched this far sideways around the previous P_w."""
        track_wheel_dy_px: int = 6
        """Sequences: and this far up and down: the wheel only bounces in the camera of the bogie frame,
        and the flange, a dark band, would otherwise slide down onto dark things passing under it."""
        track_edge_px: int = 8
        """Sequences: half width of an edge's window around its previous place (moved with the wheel);
        a crossing further than this from that place is not taken."""
        min_match_score: float = 0.4
        """Sequences: a weaker match near the previous P_w is searched again within max_drift_px of the first frame's."""
        max_drift_px: int = 40
        """Sequences: no point is looked for further than this from its place on the first frame."""
        coast_lost_edges: bool = True
        """Where no rail edge line is found, give its expected place instead of NaN."""
        first_frame_labels: bool = True
        """Sequences: a labelled first frame stands for the manual selection of [32]."""
        fit_max_samples: int = 400
        """The template and the bias come from the first this many training samples (the runner reads no more)."""

        def check(self) -> list[ConfigProblem]:
            """Sizes and counts of at least 1 (an odd blur), shares and angles within their meaning."""
            # below 1 is the count check's problem
            odd = None if self.blur_ksize < 1 or self.blur_ksize % 2 == 1 else ConfigProblem(
                "blur_ksize", self.blur_ksize, "an odd integer (1: no blur)")
            counts = ("template_size", "blur_ksize", "hough_threshold", "edge_window_px", "fit_max_samples")
            distances = ("hough_min_length", "hough_max_gap", "calib_edge_px", "refit_px", "track_wheel_px",
                         "track_wheel_dy_px", "track_edge_px", "max_drift_px")
            problems = found(*(at_least(key, getattr(self, key), 1, integer=True) for key in counts),
                             *(at_least(key, getattr(self, key), 0) for key in distances),
                             between("template_above", self.template_above, 0, 1),
                             between("stretch_percentile", self.stretch_percentile, 0, 49.9),
                             between("edge_angle_tol_deg", self.edge_angle_tol_deg, 0, 90),
                             at_least("edge_window_scale", self.edge_window_scale, 1),
                             between("min_match_score", self.min_match_score, -1, 1))
            problems += positive_range("canny_low", self.canny_low, "canny_high", self.canny_high)
            return [*super().check(), *problems, *found(odd)]

    def __init__(self, config: "TemplateLineDetector.Config") -> None:
        super().__init__(config)
        self.still: _Reference | None = None
        self.sequence: _Reference | None = None
        self.track: FrameTrack | None = None
        """Where the points of the sequence begun last were on its first and its last frame."""

    # --- image views -------------------------------------------------------------------------

    def _views(self, image: np.ndarray) -> _Views:
        """Grey image, Canny edges of its blurred and contrast-stretched copy, and its gradients."""
        c = self.config
        gray = to_gray(image)
        blurred = cv2.GaussianBlur(gray, (c.blur_ksize, c.blur_ksize), 0) if c.blur_ksize > 1 else gray
        if c.stretch_percentile > 0:
            # Dark frames (low exposure) would lose their edges under fixed Canny thresholds.
            lo, hi = np.percentile(blurred, (c.stretch_percentile, 100 - c.stretch_percentile))
            blurred = ((blurred - lo) * (255.0 / max(hi - lo, 1.0))).astype(np.float32)
        edges = cv2.Canny(np.clip(blurred, 0, 255).astype(np.uint8), c.canny_low, c.canny_high)
        return _Views(gray, edges, cv2.Sobel(blurred, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(blurred, cv2.CV_32F, 0, 1, ksize=3))

    def _segments(self, views: _Views, centre: np.ndarray, half: int) -> np.ndarray:
        """Hough segments (x0, y0, x1, y1 in RoI pixels) in the square window of half side half·edge_window_scale."""
        c = self.config
        height, width = views.edges.shape
        side = int(round(half * c.edge_window_scale))
        x0, y0 = int(max(0, centre[0] - side)), int(max(0, centre[1] - side))
        x1, y1 = int(min(width, centre[0] + side + 1)), int(min(height, centre[1] + side + 1))
        if x1 - x0 < 3 or y1 - y0 < 3:
            return np.zeros((0, 4))
        found = cv2.HoughLinesP(views.edges[y0:y1, x0:x1], 1, np.pi / 180, c.hough_threshold,
                                minLineLength=c.hough_min_length, maxLineGap=c.hough_max_gap)
        if found is None:
            return np.zeros((0, 4))
        return found.reshape(-1, 4).astype(np.float64) + np.array([x0, y0, x0, y0])

    @staticmethod
    def _step(views: _Views, segment: np.ndarray, cross: np.ndarray) -> float:
        """Sign of the mean brightness gradient along `cross` on a segment."""
        n = max(2, int(np.hypot(segment[2] - segment[0], segment[3] - segment[1])))
        xs = np.linspace(segment[0], segment[2], n).round().astype(int).clip(0, views.gx.shape[1] - 1)
        ys = np.linspace(segment[1], segment[3], n).round().astype(int).clip(0, views.gx.shape[0] - 1)
        return float(np.sign((views.gx[ys, xs] * cross[0] + views.gy[ys, xs] * cross[1]).mean()))

    def _refit(self, views: _Views, segment: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Point and unit direction of the line fitted to the edge pixels near a segment."""
        a, b = segment[:2], segment[2:]
        d = unit(b - a)
        ys, xs = np.nonzero(views.edges)
        rel = np.stack([xs, ys], 1) - a
        along = rel @ d
        near = (np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]) <= self.config.refit_px) & (along >= -2) & (
            along <= np.hypot(*(b - a)) + 2)
        if near.sum() < 3:
            return a, d
        vx, vy, px, py = cv2.fitLine(np.stack([xs[near], ys[near]], 1).astype(np.float32), cv2.DIST_HUBER, 0, 0.01, 0.01).ravel()
        return np.array([px, py], dtype=np.float64), np.array([vx, vy], dtype=np.float64)

    def _edge_point(self, views: _Views, expected: np.ndarray, half: int, ref: _Reference, k: int) -> np.ndarray:
        """Where the rail edge k (0: P_r1, 1: P_r2) crosses the cross-section line through its expected place.

        The expected place moves with the wheel; a lateral move of the wheel slides it along the
        cross-section line, which leaves the crossing with the edge where it was.
        """
        best: tuple[float, np.ndarray] | None = None
        cos_tol = np.cos(np.radians(self.config.edge_angle_tol_deg))
        for segment in self._segments(views, expected, half):
            d = unit(segment[2:] - segment[:2])
            if np.isfinite(ref.edge_dirs[k]).all():
                if abs(d @ ref.edge_dirs[k]) < cos_tol:
                    continue
            elif abs(d @ ref.cross) > np.sin(np.radians(90 - self.config.edge_angle_tol_deg)):
                continue  # without a known direction: anything not too close to the cross-section line
            if self._step(views, segment, ref.cross) != ref.steps[k]:
                continue
            crossing = intersect(segment[:2], d, expected, ref.cross)
            if crossing is None:
                continue
            distance = float(np.hypot(*(crossing - expected)))
            if distance > half:
                continue
            if best is None or distance < best[0]:
                best = (distance, segment)
        if best is None:
            return np.full(2, np.nan)
        point, direction = self._refit(views, best[1])
        crossing = intersect(point, direction, expected, ref.cross)
        return crossing if crossing is not None else np.full(2, np.nan)

    def _labelled_edge(self, views: _Views, point: np.ndarray, cross: np.ndarray) -> tuple[np.ndarray, float]:
        """Direction and brightness step of the edge segment nearest a labelled point.

        The label need not lie on a visible outline (the field-side point is hidden behind the
        rail head from a gauge-side camera): the nearest line within `calib_edge_px` stands for it,
        and the bias takes up the offset. Without one: NaN direction and the step at the point.
        """
        best: tuple[float, np.ndarray] | None = None
        for segment in self._segments(views, point, self.config.calib_edge_px):
            d = unit(segment[2:] - segment[:2])
            rel = point - segment[:2]
            distance = abs(rel[0] * d[1] - rel[1] * d[0])
            if distance <= self.config.calib_edge_px and abs(d @ cross) < 0.95 and (best is None or distance < best[0]):
                best = (distance, segment)
        if best is None:
            x, y = int(round(point[0])), int(round(point[1]))
            patch = (slice(max(0, y - 2), y + 3), slice(max(0, x - 2), x + 3))
            step = float(np.sign((views.gx[patch] * cross[0] + views.gy[patch] * cross[1]).mean()))
            return np.full(2, np.nan), step
        return unit(best[1][2:] - best[1][:2]), self._step(views, best[1], cross)

    # --- calibration ---------------------------------------------------------------------

    def _template_from(self, crops: Sequence[Sample], views: Sequence[_Views]) -> np.ndarray:
        """Mean normalised flange patch around the labelled P_w of the crops."""
        t = self.config.template_size
        patches = []
        for crop, view in zip(crops, views):
            x0, y0 = (np.round(crop.keypoints[0] - self._anchor())).astype(int)
            if 0 <= x0 and 0 <= y0 and x0 + t <= view.gray.shape[1] and y0 + t <= view.gray.shape[0]:
                patches.append(normalised(view.gray[y0 : y0 + t, x0 : x0 + t]))
        if not patches:
            raise ValueError("template_line: no labelled sample has its flange point far enough inside the RoI")
        return np.mean(patches, axis=0).astype(np.float32)

    def _reference_from(self, crops: Sequence[Sample]) -> _Reference:
        """Template and rail geometry relative to P_w from labelled crops; bias zero."""
        views = [self._views(c.image) for c in crops]
        points = np.stack([c.keypoints for c in crops]).astype(np.float64)
        crosses = [unit(p[2] - p[0]) for p in points]
        cross = mean_direction(crosses)
        # Orient the mean like the samples (P_w towards P_r2).
        cross = cross if np.nansum([c @ cross for c in crosses]) >= 0 else -cross
        steps, edge_dirs = [], []
        for k in (1, 2):
            found = [self._labelled_edge(v, p[k], cross) for v, p in zip(views, points)]
            steps.append(1.0 if np.sum([f[1] for f in found]) >= 0 else -1.0)
            edge_dirs.append(mean_direction([f[0] for f in found]))
        return _Reference(
            template=self._template_from(crops, views),
            offsets=np.median(points[:, 1:] - points[:, :1], axis=0),
            cross=cross,
            edge_dirs=np.stack(edge_dirs),
            steps=np.asarray(steps),
        )

    def fit_count(self) -> int:
        """fit_max_samples: the runner reads no more of the training split."""
        return self.config.fit_max_samples

    def fit(self, samples: Sequence[Sample]) -> None:
        """Calibrate for stills on labelled training samples (crops, or full frames cropped by meta.roi_box)."""
        labelled = [s for s in samples if s.keypoints is not None and np.isfinite(s.keypoints).all()]
        if not labelled:
            raise ValueError("template_line: fit() needs labelled samples")
        labelled = labelled[: self.config.fit_max_samples]
        crops = [as_crop(s, CROP_SIZE) for s in labelled]
        reference = self._reference_from(crops)
        detected = np.stack([self._detect(self._views(c.image), reference) for c in crops])
        residual = detected - np.stack([c.keypoints for c in crops])
        # Only good detections say something about the systematic offset; misses would drag it.
        good = np.abs(residual) < 5.0
        reference.bias = np.array([
            [np.median(residual[good[:, k, a], k, a]) if good[:, k, a].any() else 0.0 for a in range(2)]
            for k in range(3)
        ])
        self.still = reference
        self.sequence, self.track = None, None

    def begin_sequence(self, samples: Sequence[Sample]) -> None:
        """Calibrate on the RoI crops of a sequence's first frames; frames then follow each other until the next call."""
        if not samples or samples[0].meta.sequence is None:
            self.sequence, self.track = None, None
            return
        first = samples[0]
        if self.config.first_frame_labels and first.keypoints is not None and np.isfinite(first.keypoints).all():
            start = np.asarray(first.keypoints, dtype=np.float64)
        elif self.still is not None:
            start = self._detect(self._views(first.image), self.still)
            if not np.isfinite(start).all():
                raise ValueError(f"template_line: cannot locate the points on the first frame of {first.meta.sequence!r}")
        else:
            raise ValueError("template_line: an unlabelled sequence needs fit() on training stills first")
        reference = self._reference_from([Sample(first.image, start.astype(np.float32), first.meta)])
        if self.still is not None:
            # One frame gives a noisy brightness step; the stills' vote is sturdier where there is one.
            reference.steps = self.still.steps
            reference.edge_dirs = np.where(np.isfinite(reference.edge_dirs), reference.edge_dirs, self.still.edge_dirs)
        # The offset between the labels and the lines found on the first frame stays with the sequence.
        drift = self.config.max_drift_px
        found = self._detect(self._views(first.image), reference, FrameTrack(start, start, drift))
        reference.bias = np.where(np.isfinite(found), found - start, 0.0)
        self.sequence = reference
        self.track = FrameTrack(start, start + reference.bias, drift)

    # --- detection -------------------------------------------------------------------------

    def _anchor(self) -> np.ndarray:
        """Position of P_w in the template (x, y from its top-left pixel)."""
        t = self.config.template_size
        return np.array([(t - 1) / 2, self.config.template_above * (t - 1)])

    def _match(self, gray: np.ndarray, template: np.ndarray, window: tuple[int, int, int, int] | None) -> tuple[np.ndarray, float]:
        """Best template position (P_w, sub-pixel) in the window (x0, y0, x1, y1) or the whole image, and its score."""
        t = template.shape[0]
        height, width = gray.shape
        x0, y0, x1, y1 = window if window else (0, 0, width, height)
        x0, y0 = max(0, x0), max(0, y0)
        x1, y1 = min(width, max(x1, x0 + t)), min(height, max(y1, y0 + t))
        region = gray[y0:y1, x0:x1]
        if region.shape[0] < t or region.shape[1] < t:
            return np.array([np.nan, np.nan]), -1.0
        scores = cv2.matchTemplate(region, template, cv2.TM_CCOEFF_NORMED)
        _, best, _, (u, v) = cv2.minMaxLoc(scores)
        du = parabola_peak(scores[v, u - 1], scores[v, u], scores[v, u + 1]) if 0 < u < scores.shape[1] - 1 else 0.0
        dv = parabola_peak(scores[v - 1, u], scores[v, u], scores[v + 1, u]) if 0 < v < scores.shape[0] - 1 else 0.0
        return np.array([x0 + u + du, y0 + v + dv]) + self._anchor(), float(best)

    def _window(self, centre: np.ndarray, half_x: int, half_y: int) -> tuple[int, int, int, int]:
        """The search window (x0, y0, x1, y1) of template positions whose P_w lies within (half_x, half_y) of a place."""
        x0, y0 = (centre - self._anchor() - np.array([half_x, half_y])).astype(int)
        t = self.config.template_size
        return (int(x0), int(y0), int(x0) + t + 2 * half_x + 1, int(y0) + t + 2 * half_y + 1)

    def _detect(self, views: _Views, ref: _Reference, track: FrameTrack | None = None) -> np.ndarray:
        """The three points in one RoI: near the track's places where it has found the wheel; else by a search
        of the whole RoI."""
        c = self.config
        points = np.full((3, 2), np.nan)
        guess = track.expected(0, ref.bias) if track is not None else None
        if guess is not None:
            wheel, score = self._match(views.gray, ref.template, self._window(guess, c.track_wheel_px, c.track_wheel_dy_px))
            if score < c.min_match_score:
                wide = self._window(track.origin[0], c.max_drift_px, c.track_wheel_dy_px)
                wheel, score = self._match(views.gray, ref.template, wide)
        else:
            wheel, score = self._match(views.gray, ref.template, None)
        if not np.isfinite(wheel).all():
            return points
        points[0] = wheel
        for k in (0, 1):
            # A rail line is followed from its own last place: a wheel mismatch must not drag it.
            followed = track.expected(k + 1, ref.bias) if guess is not None else None
            if followed is not None:
                expected, half = followed, c.track_edge_px
            else:
                expected, half = wheel + ref.offsets[k], c.edge_window_px
            found = self._edge_point(views, expected, half, ref, k)
            # A line lost for a frame (clutter, a switch rail) is coasted at its expected place, as
            # a line tracker would; a still without its line gets its expected place as a guess.
            points[k + 1] = found if np.isfinite(found).all() or not c.coast_lost_edges else expected
        return points - ref.bias

    def predict(self, images: np.ndarray) -> np.ndarray:
        """N×3×2 points per RoI image; in a sequence each frame is searched near the previous one."""
        reference = self.sequence or self.still
        if reference is None:
            raise RuntimeError("template_line: call fit() (stills) or begin_sequence() (sequences) before predict()")
        out = np.empty((len(images), 3, 2), dtype=np.float32)
        for i, image in enumerate(images):
            points = self._detect(self._views(image), reference, self.track)
            if self.track is not None:
                self.track.follow(points)
            out[i] = points
        return out

    def complexity(self) -> dict[str, float]:
        """Parameters and FLOPs do not apply to a classical detector."""
        return {}
