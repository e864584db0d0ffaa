"""Runs of the real runner in this process, and third-party plugins installed for one test.

A plugin distribution here is a module plus a .dist-info folder with its entry points on
sys.path: importlib.metadata finds it as it finds a pip-installed one, without a venv.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from benchbench.records.record import RunRecord


def install_plugins(root: Path, monkeypatch: pytest.MonkeyPatch, module: str, source: str,
                    entry_points: dict[str, dict[str, str]], distribution: str = "misbehaving-plugins") -> None:
    """Put a distribution `distribution` 0.1.0 with `module` (its `source`) and `entry_points` {group: {name: object}} on sys.path."""
    site = root / "site"
    site.mkdir(parents=True, exist_ok=True)
    (site / f"{module}.py").write_text(textwrap.dedent(source))
    info = site / f"{distribution.replace('-', '_')}-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {distribution}\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text("".join(
        f"[{group}]\n" + "".join(f"{name} = {module}:{obj}\n" for name, obj in names.items())
        for group, names in entry_points.items()
    ))
    monkeypatch.syspath_prepend(str(site))


def run_once(out: Path, *overrides: str) -> RunRecord:
    """The record of one run of benchbench.run.runner with these overrides, writing under `out`."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from benchbench.run.schema import register_configs
    from benchbench.run.__main__ import CONF_DIR
    from benchbench.run.runner import run

    register_configs(warn=False)
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=[f"output.dir={out}", "speed.enabled=false", *overrides])
    run_dir = out / "run"
    run_dir.mkdir(parents=True, exist_ok=True)
    return run(cfg, run_dir)
