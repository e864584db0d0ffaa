"""The classical baseline (Sect. 4.3, ref. [32]): wheel flange by template matching, rail head edges by lines.

P_w: normalised cross-correlation (cv2.matchTemplate) of the RoI with a template of the wheel
flange, refined to sub-pixel by a parabola through the peak. P_r1, P_r2: Canny edges and
cv2.HoughLinesP in a window around each edge's expected place; the chosen segment is the one of
the expected brightness step (dark→bright or bright→dark, learned at calibration) nearest to that
place, refitted to its edge pixels (cv2.fitLine), and the point is where that line crosses the
expected height. The rail points' expected places are taken relative to P_w (wheel and rail move
together in the camera of the bogie frame).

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

from dataclasses import dataclass
from typing import ClassVar, Sequence

import cv2
import numpy as np

from benchbench.contracts import Detector, PluginConfig, Sample
from benchbench.keypoints import CROP_SIZE
from benchbench_plugins.roi.boxes import centred_box, frame_wh, keypoint_centre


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
    """A labelled sample as the size×size RoI crop the detector sees (full frames are cropped by meta.roi_box)."""
    height, width = sample.image.shape[:2]
    if (width, height) == (size, size) or sample.keypoints is None:
        return sample
    if sample.meta.roi_box is not None:
        x, y, w, h = (int(v) for v in sample.meta.roi_box)
    else:
        x, y, w, h = centred_box(*keypoint_centre(sample.keypoints), frame_wh(sample), size)
    image = np.ascontiguousarray(sample.image[y : y + h, x : x + w])
    return Sample(image=image, keypoints=sample.keypoints - np.float32([x, y]), meta=sample.meta)


@dataclass
class _Reference:
    """What calibration gives: template, expected offsets of the rail points from P_w, their steps, biases."""

    template: np.ndarray
    offsets: np.ndarray
    """(2, 2): P_r1 − P_w and P_r2 − P_w."""
    steps: np.ndarray
    """(2,): sign of the horizontal brightness step (left to right) at P_r1, P_r2."""
    bias: np.ndarray
    """(3, 2): mean (detected − labelled), subtracted from detections."""
    wheel_xy: np.ndarray
    """Expected P_w in the RoI (mean of the calibration labels)."""


class TemplateLineDetector(Detector):
    """Template matching for P_w, line detection for P_r1/P_r2; a Detector with no network."""

    input_size: ClassVar[tuple[int, int]] = (CROP_SIZE, CROP_SIZE)
    """The runner crops full frames to this RoI size."""
    fit_split: ClassVar[str] = "train"
    """The runner calls fit() with this split's samples before predicting."""
    needs_fit: ClassVar[bool] = True

    @dataclass
    class Config(PluginConfig):
        template_size: int = 40
        """Side of the square flange template, px."""
        blur_ksize: int = 5
        """Gaussian blur before Canny (odd; 1 = none)."""
        stretch_percentile: float = 1.0
        """Grey levels are stretched from this percentile to its complement before Canny (0: off)."""
        canny_low: float = 30.0
        canny_high: float = 90.0
        hough_threshold: int = 20
        hough_min_length: int = 25
        hough_max_gap: int = 8
        max_line_angle_deg: float = 35.0
        """Largest angle of a rail edge from the image vertical."""
        edge_window_x_px: int = 24
        """Stills: half width of the window around an edge's expected x."""
        edge_window_y_px: int = 40
        """Half height of the window (both modes) around an edge's expected y."""
        refit_px: float = 2.0
        """Edge pixels this close to the chosen segment are refitted to a line."""
        track_wheel_px: int = 16
        """Sequences: the template is searched this far around the previous P_w."""
        track_edge_px: int = 10
        """Sequences: half width of an edge's window around its previous x."""
        min_match_score: float = 0.4
        """Sequences: a weaker match near the previous P_w is searched again in the whole RoI."""
        first_frame_labels: bool = True
        """Sequences: a labelled first frame stands for the manual selection of [32]."""
        fit_max_samples: int = 400
        """At most this many training samples are used for the template and the bias."""

    def __init__(self, config: "TemplateLineDetector.Config") -> None:
        super().__init__(config)
        self.still: _Reference | None = None
        self.sequence: _Reference | None = None
        self.previous: np.ndarray | None = None

    # --- calibration ---------------------------------------------------------------------

    def _template_from(self, crops: Sequence[Sample]) -> np.ndarray:
        """Mean normalised flange patch around the labelled P_w of the crops."""
        t = self.config.template_size
        patches = []
        for crop in crops:
            gray = to_gray(crop.image)
            x0, y0 = (np.round(crop.keypoints[0] - (t - 1) / 2)).astype(int)
            if 0 <= x0 and 0 <= y0 and x0 + t <= gray.shape[1] and y0 + t <= gray.shape[0]:
                patches.append(normalised(gray[y0 : y0 + t, x0 : x0 + t]))
        if not patches:
            raise ValueError("template_line: no labelled sample has its flange point far enough inside the RoI")
        return np.mean(patches, axis=0).astype(np.float32)

    def _reference_from(self, crops: Sequence[Sample]) -> _Reference:
        """Template, offsets and brightness steps from labelled crops; bias zero."""
        points = np.stack([c.keypoints for c in crops]).astype(np.float64)
        steps = []
        for k in (1, 2):
            signs = [self._step_at(to_gray(c.image), c.keypoints[k]) for c in crops]
            steps.append(1.0 if np.sum(signs) >= 0 else -1.0)
        return _Reference(
            template=self._template_from(crops),
            offsets=np.median(points[:, 1:] - points[:, :1], axis=0),
            steps=np.asarray(steps),
            bias=np.zeros((3, 2)),
            wheel_xy=np.median(points[:, 0], axis=0),
        )

    def _step_at(self, gray: np.ndarray, point: np.ndarray) -> float:
        """Sign of the horizontal brightness step around a point (mean Sobel-x over a small patch)."""
        x, y = int(round(point[0])), int(round(point[1]))
        sobel = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)
        patch = sobel[max(0, y - 6) : y + 7, max(0, x - 2) : x + 3]
        return float(np.sign(patch.mean())) if patch.size else 0.0

    def fit(self, samples: Sequence[Sample]) -> None:
        """Calibrate for stills on labelled training samples (crops, or full frames cropped by meta.roi_box)."""
        labelled = [as_crop(s, CROP_SIZE) for s in samples if s.keypoints is not None]
        if not labelled:
            raise ValueError("template_line: fit() needs labelled samples")
        rng = np.random.default_rng(0)
        if len(labelled) > self.config.fit_max_samples:
            labelled = [labelled[i] for i in rng.choice(len(labelled), self.config.fit_max_samples, replace=False)]
        reference = self._reference_from(labelled)
        detected = np.stack([self._detect(to_gray(c.image), reference, None) for c in labelled])
        truth = np.stack([c.keypoints for c in labelled])
        residual = detected - truth
        # Only good detections say something about the systematic offset; misses would drag it.
        good = np.abs(residual) < 5.0
        reference.bias = np.stack([
            [np.median(residual[good[:, k, a], k, a]) if good[:, k, a].any() else 0.0 for a in range(2)]
            for k in range(3)
        ])
        self.still = reference
        self.sequence, self.previous = None, None

    def begin_sequence(self, samples: Sequence[Sample]) -> None:
        """Calibrate on the RoI crops of a sequence's first frames; frames then follow each other until the next call."""
        if not samples or samples[0].meta.sequence is None:
            self.sequence, self.previous = None, None
            return
        first = samples[0]
        if self.config.first_frame_labels and first.keypoints is not None and not np.isnan(first.keypoints).any():
            reference = self._reference_from([first])
            start = np.asarray(first.keypoints, dtype=np.float64)
        elif self.still is not None:
            start = self._detect(to_gray(first.image), self.still, None)
            located = Sample(image=first.image, keypoints=start.astype(np.float32), meta=first.meta)
            reference = self._reference_from([located])
            reference.steps = self.still.steps
        else:
            raise ValueError("template_line: an unlabelled sequence needs fit() on training stills first")
        self.sequence = reference
        self.previous = start

    # --- detection -------------------------------------------------------------------------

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
        return np.array([x0 + u + du + (t - 1) / 2, y0 + v + dv + (t - 1) / 2]), float(best)

    def _edge_x(self, gray: np.ndarray, edges: np.ndarray, expected: np.ndarray, half_width: int, step: float) -> float:
        """x where the rail edge of the given brightness step crosses the expected height, nearest the expected x."""
        c = self.config
        height, width = gray.shape
        x0, x1 = int(max(0, expected[0] - half_width)), int(min(width, expected[0] + half_width + 1))
        y0, y1 = int(max(0, expected[1] - c.edge_window_y_px)), int(min(height, expected[1] + c.edge_window_y_px + 1))
        if x1 - x0 < 3 or y1 - y0 < 3:
            return float("nan")
        window = edges[y0:y1, x0:x1]
        segments = cv2.HoughLinesP(window, 1, np.pi / 180, c.hough_threshold,
                                   minLineLength=c.hough_min_length, maxLineGap=c.hough_max_gap)
        if segments is None:
            return float("nan")
        sobel = cv2.Sobel(gray[y0:y1, x0:x1], cv2.CV_32F, 1, 0, ksize=3)
        best: tuple[float, np.ndarray] | None = None
        for xa, ya, xb, yb in segments.reshape(-1, 4).astype(np.float64):
            dx, dy = float(xb - xa), float(yb - ya)
            if abs(np.degrees(np.arctan2(abs(dx), abs(dy)))) > c.max_line_angle_deg:
                continue
            n = max(2, int(np.hypot(dx, dy)))
            xs, ys = np.linspace(xa, xb, n).round().astype(int), np.linspace(ya, yb, n).round().astype(int)
            if np.sign(sobel[ys, xs].mean()) != step:
                continue
            x_at = xa + dx * (expected[1] - y0 - ya) / dy if dy else float(xa)
            distance = abs(x0 + x_at - expected[0])
            if best is None or distance < best[0]:
                best = (distance, np.array([xa, ya, xb, yb], dtype=np.float64))
        if best is None:
            return float("nan")
        return x0 + self._refit(window, best[1], expected[1] - y0)

    def _refit(self, window: np.ndarray, segment: np.ndarray, y: float) -> float:
        """x at height y of the line fitted to the edge pixels near a Hough segment."""
        ys, xs = np.nonzero(window)
        xa, ya, xb, yb = segment
        length = np.hypot(xb - xa, yb - ya)
        distance = np.abs((xb - xa) * (ya - ys) - (xa - xs) * (yb - ya)) / max(length, 1e-9)
        near = distance <= self.config.refit_px
        if near.sum() < 2:
            return float(xa + (xb - xa) * (y - ya) / (yb - ya)) if yb != ya else float(xa)
        vx, vy, px, py = cv2.fitLine(np.stack([xs[near], ys[near]], 1).astype(np.float32), cv2.DIST_HUBER, 0, 0.01, 0.01).ravel()
        return float(px + vx * (y - py) / vy) if abs(vy) > 1e-6 else float(px)

    def _edges(self, gray: np.ndarray) -> np.ndarray:
        """Canny edge map of the (blurred, contrast-stretched) grey image."""
        c = self.config
        blurred = cv2.GaussianBlur(gray, (c.blur_ksize, c.blur_ksize), 0) if c.blur_ksize > 1 else gray
        if c.stretch_percentile > 0:
            # Dark frames (low exposure) would lose their edges under fixed Canny thresholds.
            lo, hi = np.percentile(blurred, (c.stretch_percentile, 100 - c.stretch_percentile))
            blurred = (blurred - lo) * (255.0 / max(hi - lo, 1.0))
        return cv2.Canny(np.clip(blurred, 0, 255).astype(np.uint8), c.canny_low, c.canny_high)

    def _detect(self, gray: np.ndarray, reference: _Reference, previous: np.ndarray | None) -> np.ndarray:
        """The three points in one grey RoI, near `previous` where given, bias removed."""
        c = self.config
        points = np.full((3, 2), np.nan)
        if previous is not None and np.isfinite(previous[0]).all():
            px, py = previous[0] + reference.bias[0]
            half = c.track_wheel_px + (c.template_size - 1) / 2
            wheel, score = self._match(gray, reference.template, (int(px - half), int(py - half), int(px + half + 2), int(py + half + 2)))
            if score < c.min_match_score:
                wheel, score = self._match(gray, reference.template, None)
        else:
            wheel, score = self._match(gray, reference.template, None)
        if not np.isfinite(wheel).all():
            return points
        points[0] = wheel
        edges = self._edges(gray)
        for k in (1, 2):
            expected = wheel + reference.offsets[k - 1]
            half_width = c.edge_window_x_px
            if previous is not None and np.isfinite(previous[k]).all():
                expected = np.array([previous[k, 0] + reference.bias[k, 0], expected[1]])
                half_width = c.track_edge_px
            points[k] = (self._edge_x(gray, edges, expected, half_width, reference.steps[k - 1]), expected[1])
        return points - reference.bias

    def predict(self, images: np.ndarray) -> np.ndarray:
        """N×3×2 points per RoI image; in a sequence each frame is searched near the previous one."""
        reference = self.sequence or self.still
        if reference is None:
            raise RuntimeError("template_line: call fit() (stills) or begin_sequence() (sequences) before predict()")
        out = np.empty((len(images), 3, 2), dtype=np.float32)
        for i, image in enumerate(images):
            points = self._detect(to_gray(image), reference, self.previous if self.sequence else None)
            if self.sequence is not None:
                # A lost point keeps its last place so the next frame still has somewhere to look.
                self.previous = np.where(np.isfinite(points), points, self.previous)
            out[i] = points
        return out

    def complexity(self) -> dict[str, float]:
        """Parameters and FLOPs do not apply to a classical detector."""
        return {}
