"""python -m benchbench.report.zoo RESULTS_DIR --out docs/model-zoo.md: the model zoo page from reference records.

One section per detector: its weights file and size, parameters and MACs, its accuracy and D gain on
each data of the records (detector alone: no refiner, tracker=none, PyTorch, the whole data), and its frames per
second on each backend and precision of the speed runs (Tab. 5).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from benchbench.core.registry import PluginError, get_plugin_class
from benchbench.records.table import load_records
from benchbench.report.blocks import is_data_key, varying_keys
from benchbench.report.cells import MISSING, key_text, to_markdown
from benchbench.report.paper import records_folders, speed_runs
from benchbench.report.tab5 import tab5
from benchbench.report.tables import make_table

ACCURACY: tuple[str, ...] = ("bin_0_1.P_w", "bin_0_1.P_r1", "bin_0_1.mean3", "bin_gt_20.mean3", "disp_gain.raw",
                             "disp_rmse_mm.raw")
"""What the zoo shows of a detector on each data."""
SPEED: tuple[str, ...] = ("throughput", "latency", "pipeline")
"""The frames per second the zoo shows per backend: batch-16 throughput, 1000 / batch-1 latency, end to end."""


def weights_text(detector: str, params: float | None) -> str:
    """The detector's shipped weights file (under plugins/) and its size, or why it has none."""
    try:
        shipped = getattr(get_plugin_class("detector", detector), "shipped_weights", None)
    except PluginError:
        return "plugin not installed here"
    if shipped is None:
        return "none (no network)"
    import benchbench_plugins

    name = "plugins/" + shipped.relative_to(Path(benchbench_plugins.__file__).resolve().parent).as_posix()
    if shipped.is_file():
        return f"`{name}` ({shipped.stat().st_size / 1e6:.1f} MB)"
    fp32 = f", {4 * params / 1e6:.0f} MB in fp32" if params else ""
    return f"not shipped (`{name}`{fp32}): train it (docs/reference-results.md)"


def accuracy_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Every detector's own points on each data (tracker=none, PyTorch, no limit), rows keyed by `data` (what
    tells the data apart, as one text) and detector."""
    chosen = frame[(frame["status"] == "ok") & (frame["tracker"] == "none") & (frame["backend"] == "pytorch")]
    if "cfg.limit" in chosen.columns:
        chosen = chosen[chosen["cfg.limit"].isna()]
    if chosen.empty:
        raise ValueError("no ok records of a detector alone (tracker=none, backend=pytorch, no limit)")
    table = make_table(chosen, None, list(ACCURACY))
    names = list(table.index.names)
    data = [n for n in varying_keys(table) if is_data_key(n)]
    labels = [", ".join(text if n == "dataset" else f"{n}={text}" for n in data
                        if (text := key_text(dict(zip(names, index))[n])) != MISSING) or "all"
              for index in table.index]
    table.index = pd.MultiIndex.from_arrays([labels, table.index.get_level_values("detector")],
                                            names=["data", "detector"])
    return table.drop(columns="n") if (table["n"] == 1).all() else table


def speed_table(frame: pd.DataFrame) -> pd.DataFrame | None:
    """Frames per second of every detector per backend and precision on the speed runs; None without them."""
    runs = speed_runs(frame)
    runs = runs[runs["status"] == "ok"] if not runs.empty else runs
    if runs.empty:
        return None
    return pd.concat([tab5(runs, fps)[[f"fps.{fps}"]] for fps in SPEED], axis=1)


def rows_of(table: pd.DataFrame | None, detector: str) -> pd.DataFrame | None:
    """The rows of one detector, without the detector key; None where it has none."""
    if table is None or detector not in table.index.get_level_values("detector"):
        return None
    return table.xs(detector, level="detector")


def section(frame: pd.DataFrame, detector: str, accuracy: pd.DataFrame, speed: pd.DataFrame | None) -> list[str]:
    """The Markdown lines of one detector's section."""
    ok = frame[(frame["status"] == "ok") & (frame["detector"] == detector)]
    sizes = {m: pd.to_numeric(ok[m], errors="coerce").dropna() for m in ("params", "macs") if m in ok.columns}
    params, macs = (sizes[m].iloc[0] if m in sizes and len(sizes[m]) else None for m in ("params", "macs"))
    lines = [f"## {detector}", "", f"- weights: {weights_text(detector, params)}"]
    if params:
        lines.append(f"- parameters: {params / 1e6:.2f} M; multiply-adds per 256×256 image: {macs / 1e9:.2f} G")
    mine = rows_of(accuracy, detector)
    lines += ["", "Accuracy of its own points (tracker=none, PyTorch fp32; D gain: slope of detected on true D):",
              "", to_markdown(mine) if mine is not None else "no records"]
    fast = rows_of(speed, detector)
    if fast is not None:
        lines += ["", "Speed on the runs of Tab. 5:", "", to_markdown(fast)]
    return lines + [""]


def summary(frame: pd.DataFrame, accuracy: pd.DataFrame, speed: pd.DataFrame | None) -> list[str]:
    """The overview table: per detector its size, its accuracy on the (clean) data most detectors ran on, and
    its fastest backend."""
    counts = accuracy.index.get_level_values("data").value_counts()
    # the clean data where as many detectors ran on it as on any other
    data = max(counts.index, key=lambda label: (counts[label], "corruption=none" in label))
    shared = accuracy.xs(data, level="data")
    rows = []
    for detector in sorted(frame.loc[frame["status"] == "ok", "detector"].unique()):
        ok = frame[(frame["status"] == "ok") & (frame["detector"] == detector)]
        row = {m: pd.to_numeric(ok[m], errors="coerce").dropna().iloc[0] if m in ok.columns
               and pd.to_numeric(ok[m], errors="coerce").notna().any() else None for m in ("params", "macs")}
        row.update({m: shared.at[detector, m] if detector in shared.index else None
                    for m in ("bin_0_1.P_w", "bin_0_1.mean3", "disp_gain.raw")})
        fast = rows_of(speed, detector)
        if fast is not None and fast["fps.throughput"].notna().any():
            best = fast["fps.throughput"].astype(float).idxmax()
            row["fps.throughput"] = fast.at[best, "fps.throughput"]
            row["fastest backend"] = " ".join(str(v) for v in (best if isinstance(best, tuple) else (best,))
                                              if v != MISSING) or MISSING
        rows.append(pd.Series(row, name=detector))
    table = pd.DataFrame(rows).rename_axis("detector")
    return [f"Accuracy on {data}; FPS of the fastest backend of Tab. 5 (batch 16):", "", to_markdown(table), ""]


def zoo_page(roots: list[Path]) -> str:
    """The model zoo page of every detector in the records under `roots`, as Markdown."""
    folders = records_folders(roots)
    frame = load_records(folders)
    if frame.empty:
        raise ValueError(f"no records under {', '.join(map(str, roots))}")
    # a detector's page is about its own points and network: a refined pipeline is a row of the reports instead
    frame = frame[frame["refiner"] == "none"]
    accuracy, speed = accuracy_table(frame), speed_table(frame)
    shown = ", ".join(f"`{_shown(f, roots)}`" for f in folders)
    lines = ["# Model zoo", "",
             "Every detector of the reference benchmark: its weights, size, accuracy on each data and speed on "
             "each backend, measured on a 2-core Xeon CPU. Written by `python -m benchbench.report.zoo results "
             f"--out docs/model-zoo.md` from the records in {shown}; "
             "[reference-results.md](reference-results.md) gives the commands that made them.", "",
             *summary(frame, accuracy, speed)]
    for detector in sorted(frame.loc[frame["status"] == "ok", "detector"].unique()):
        lines += section(frame, detector, accuracy, speed)
    return "\n".join(lines).rstrip() + "\n"


def _shown(folder: Path, roots: list[Path]) -> str:
    """A records folder as named from the folder above the root it was found under."""
    for root in roots:
        if folder.resolve().is_relative_to(root.resolve()):
            return (Path(root.name) / folder.resolve().relative_to(root.resolve())).as_posix()
    return folder.as_posix()


def main(argv: list[str] | None = None) -> int:
    """Write (or print) the model zoo page."""
    parser = argparse.ArgumentParser(prog="python -m benchbench.report.zoo", description="Write the model zoo "
                                     "page (per detector: weights file and size, parameters, MACs, accuracy and D "
                                     "gain on each data, FPS per backend) from every records folder under the paths.")
    parser.add_argument("paths", nargs="+", help="folders holding records folders (e.g. results)")
    parser.add_argument("--out", type=Path, default=None, help="the Markdown file to write (default: print it)")
    args = parser.parse_args(argv)
    try:
        page = zoo_page([Path(p) for p in args.paths])
    except (ValueError, FileNotFoundError) as exc:
        print(f"benchbench.report.zoo: {exc}", file=sys.stderr)
        return 2
    if args.out is None:
        print(page, end="")
    else:
        args.out.write_text(page)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
