"""benchbench: benchmark of virtual point detection and tracking on the wheel and the rail.

The public API, as timm's::

    import benchbench

    benchbench.list_plugins("detector")             # ['blazepose', 'lightpointnet', ...]
    detector = benchbench.create("detector", "lightpointnet", batch_size=8)
    points = detector.predict(images)               # N×256×256×3 uint8 RGB -> N×3×2 float32
    frame = benchbench.load_records("results")      # every record as one pandas DataFrame
    benchbench.point_metrics(points, truth, mm_per_px=0.78)["bin_0_1.mean3"]

Names are resolved on first use, so `import benchbench` stays light.
"""

from __future__ import annotations

from importlib import import_module
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable

__version__ = "0.1.0"

_METRICS: dict[str, str] = {
    "point_metrics": "benchbench.metrics.bins",
    "x_errors": "benchbench.metrics.bins",
    "bin_shares": "benchbench.metrics.bins",
    "roi_hit_rate": "benchbench.metrics.roi",
    "sequence_metrics": "benchbench.metrics.sequence",
    "stills_metrics": "benchbench.metrics.stills",
}
"""The metric functions, re-exported from benchbench.metrics."""

if TYPE_CHECKING:
    import pandas as pd

    from benchbench.core.contracts import Plugin
    from benchbench.core.registry import PIPELINE_AXES as AXES
    from benchbench.metrics.bins import bin_shares, point_metrics, x_errors
    from benchbench.metrics.roi import roi_hit_rate
    from benchbench.metrics.sequence import sequence_metrics
    from benchbench.metrics.stills import stills_metrics


def list_plugins(axis: str) -> list[str]:
    """Names of the installed plugins of one axis (dataset, corruption, roi, detector, backend, tracker)."""
    from benchbench.core.registry import names

    return names(_axis(axis))


def create(axis: str, name: str, **options: Any) -> "Plugin":
    """A plugin built with its defaults and `options` (the fields of its Config), as a run builds it."""
    from benchbench.core.config import build_plugin

    return build_plugin(_axis(axis), {"name": name, **options})


def load_records(folders: str | Path | Iterable[str | Path] = "results") -> "pd.DataFrame":
    """Every run record under the given folders (or record files) as one DataFrame, one row per run."""
    from benchbench.records.table import load_records as load

    return load([folders] if isinstance(folders, (str, Path)) else list(folders))


def _axis(axis: str) -> str:
    """The axis name, or a ValueError naming the axes that exist."""
    from benchbench.core.registry import PIPELINE_AXES

    if axis not in PIPELINE_AXES:
        raise ValueError(f"unknown axis {axis!r}; axes: {', '.join(PIPELINE_AXES)}")
    return axis


def __getattr__(name: str) -> Any:
    """AXES (the plugin axes in pipeline order) and the metric functions, imported when first used."""
    if name == "AXES":
        return import_module("benchbench.core.registry").PIPELINE_AXES
    if name in _METRICS:
        return getattr(import_module(_METRICS[name]), name)
    raise AttributeError(f"module 'benchbench' has no attribute {name!r}")


__all__ = ["AXES", "create", "list_plugins", "load_records", *_METRICS]
