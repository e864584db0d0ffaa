"""How each metric key is shown in a table: its readable label (text and LaTeX), unit scale, decimals and best."""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

HIGH, LOW = "high", "low"


@dataclass(frozen=True)
class Column:
    """The face of one table column."""

    text: str
    """Label in Markdown and figures (Unicode)."""
    latex: str
    """Label in LaTeX (already escaped)."""
    scale: float = 1.0
    """Stored value × scale = shown value (shares to %, params to millions)."""
    decimals: int | None = None
    """Fixed decimals of the column; None: chosen from the column's largest value."""
    better: str | None = None
    """HIGH or LOW where the column has a best value, else None."""


POINTS: dict[str, tuple[str, str]] = {
    "P_w": ("P_w", "P$_w$"),
    "P_r1": ("P_r1", "P$_{r1}$"),
    "P_r2": ("P_r2", "P$_{r2}$"),
    "mean3": ("mean3", "mean3"),
}

BINS: dict[str, tuple[str, str, str]] = {
    # name: (text range, LaTeX range, best); the miss bin is best when small
    "bin_0_1": ("0–1 px", "0--1 px", HIGH),
    "bin_1_5": ("1–5 px", "1--5 px", HIGH),
    "bin_5_20": ("5–20 px", "5--20 px", LOW),
    "bin_gt_20": ("> 20 px", "$>$20 px", LOW),
}

PER_POINT: dict[str, tuple[str, str]] = {
    # per-point errors: (label after the point, unit)
    "err_px_mean": ("err", "px"),
    "err_px_median": ("median err", "px"),
    "err_mm_mean": ("err", "mm"),
}

SPECS: dict[str, Column] = {
    "n": Column("n", "$n$", decimals=0),
    "samples": Column("samples", "samples", decimals=0),
    "n_samples": Column("samples", "samples", decimals=0),
    "n_frames": Column("frames", "frames", decimals=0),
    "miss_nan_rate": Column("NaN points (%)", "NaN points (\\%)", 100, 1, LOW),
    "n_nan_points": Column("NaN points", "NaN points", decimals=0, better=LOW),
    "implausible_rate": Column("implausible (%)", "implausible (\\%)", 100, 1, LOW),
    "implausible_count": Column("implausible frames", "implausible frames", decimals=0, better=LOW),
    "corrected_rate": Column("corrected (%)", "corrected (\\%)", 100, 1),
    "inherited_rate": Column("inherited (%)", "inherited (\\%)", 100, 1),
    "disp_jitter_mm": Column("D jitter (mm)", "D jitter (mm)", decimals=2, better=LOW),
    "disp_jitter_mm.raw": Column("D jitter raw (mm)", "D jitter raw (mm)", decimals=2, better=LOW),
    "roi_hit_rate": Column("RoI hit (%)", "RoI hit (\\%)", 100, 1, HIGH),
    "disp_rmse_mm": Column("D RMSE (mm)", "D RMSE (mm)", decimals=2, better=LOW),
    "disp_rmse_mm.raw": Column("D RMSE raw (mm)", "D RMSE raw (mm)", decimals=2, better=LOW),
    "disp_bias_mm": Column("D bias (mm)", "D bias (mm)", decimals=2),
    "disp_bias_mm.raw": Column("D bias raw (mm)", "D bias raw (mm)", decimals=2),
    "disp_gain": Column("D gain", "D gain", decimals=3),
    "disp_gain.raw": Column("D gain raw", "D gain raw", decimals=3),
    "disp_gain.ci": Column("D gain ±95%", "D gain $\\pm$95\\%", decimals=3),
    "disp_gain.raw.ci": Column("D gain raw ±95%", "D gain raw $\\pm$95\\%", decimals=3),
    "gain_measured": Column("gain measured", "gain measured"),
    "disp_drmse_mm": Column("ΔD RMSE (mm)", "$\\Delta$D RMSE (mm)", decimals=2, better=LOW),
    "disp_drmse_mm.raw": Column("ΔD RMSE raw (mm)", "$\\Delta$D RMSE raw (mm)", decimals=2, better=LOW),
    "params": Column("params (M)", "params (M)", 1e-6, 2, LOW),
    "macs": Column("MACs (G)", "MACs (G)", 1e-9, 2, LOW),
    "flops": Column("FLOPs (G)", "FLOPs (G)", 1e-9, 2, LOW),
    "macs.paper_counter": Column("Tab. 5 counter (G)", "Tab.~5 counter (G)", 1e-9, 2),
    "latency_ms.p50": Column("latency p50 (ms)", "latency p50 (ms)", decimals=1, better=LOW),
    "latency_ms.p95": Column("latency p95 (ms)", "latency p95 (ms)", decimals=1, better=LOW),
    "pipeline_fps": Column("pipeline FPS", "pipeline FPS", decimals=1, better=HIGH),
    "throughput_fps.b16": Column("FPS (batch 16)", "FPS (batch 16)", decimals=1, better=HIGH),
    "fps.throughput": Column("FPS (batch 16)", "FPS (batch 16)", decimals=1, better=HIGH),
    "fps.latency": Column("FPS (1 / latency p50)", "FPS (1 / latency p50)", decimals=1, better=HIGH),
    "fps.pipeline": Column("FPS (pipeline)", "FPS (pipeline)", decimals=1, better=HIGH),
}

LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                 "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
                 "–": "--", "Δ": r"$\Delta$", "±": r"$\pm$", ">": r"$>$", "<": r"$<$"}
_LATEX_PATTERN = re.compile("|".join(map(re.escape, LATEX_SPECIAL)))


def latex_escape(text: str) -> str:
    """Text with LaTeX's special characters (and the Unicode signs pdflatex lacks) escaped."""
    return _LATEX_PATTERN.sub(lambda m: LATEX_SPECIAL[m.group()], text)


VARIANT = "|"
"""Separates a metric key from the variant its column holds (disp_rmse_mm|kalman: D RMSE under the Kalman tracker)."""


def column_spec(key: str) -> Column:
    """The label, scale, decimals and best direction of a metric key (or another column name)."""
    if key in SPECS:
        return SPECS[key]
    if VARIANT in key:
        metric, _, variant = key.partition(VARIANT)
        inner = column_spec(metric)
        return replace(inner, text=f"{inner.text} {variant}", latex=f"{inner.latex} {latex_escape(variant)}")
    if key.startswith("Δ "):
        inner = column_spec(key.removeprefix("Δ "))
        return replace(inner, text=f"Δ {inner.text}", latex=f"$\\Delta$ {inner.latex}", better=None)
    name, _, point = key.partition(".")
    if point in POINTS:
        text, latex = POINTS[point]
        if name in BINS:
            range_text, range_latex, better = BINS[name]
            return Column(f"{text} {range_text} (%)", f"{latex} {range_latex} (\\%)", 100, 1, better)
        if name in PER_POINT:
            label, unit = PER_POINT[name]
            return Column(f"{text} {label} ({unit})", f"{latex} {label} ({unit})", decimals=2, better=LOW)
    if name == "implausible_rate" and point:
        return Column(f"implausible {point} (%)", f"implausible {latex_escape(point)} (\\%)", 100, 1, LOW)
    return Column(key, latex_escape(key))


GAIN_PARTS: dict[str, str] = {"disp_gain": "slope", "disp_gain.ci": "$\\pm$95\\%", "gain_measured": "known"}
"""The gain's columns under one 'D gain' heading where they stand side by side (Tab. 4's ΔD table)."""


@dataclass(frozen=True)
class Header:
    """A column's header in two lines: a group its neighbours may share, its label under it, and the whole label."""

    group: str | None
    """LaTeX of the group (e.g. P$_w$ x-error (\\%) over the bins of P_w), or None."""
    label: str
    """LaTeX under the group."""
    whole: Column
    """The column's face, for a column without neighbours of its group."""


def header(key: str) -> Header:
    """The two-line header of a metric key: x-error bins under their point, rule rates under 'implausible'."""
    spec = column_spec(key)
    if VARIANT in key:
        metric, _, variant = key.partition(VARIANT)
        return Header(column_spec(metric).latex, latex_escape(variant), spec)
    name, _, point = key.partition(".")
    if name in BINS and point in POINTS:
        return Header(f"{POINTS[point][1]} x-error (\\%)", BINS[name][1], spec)
    if name == "implausible_rate":
        return Header("implausible (\\%) by rule", latex_escape(point.removeprefix("rule")) if point else "any", spec)
    if key in GAIN_PARTS:
        return Header("D gain", GAIN_PARTS[key], spec)
    return Header(None, spec.latex, spec)
