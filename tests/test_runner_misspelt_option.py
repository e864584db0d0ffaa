"""A misspelt plugin option stops the run with benchbench's one line naming the options of the plugin's Config,
instead of Hydra's advice to append it (+detector.rowfrom=3), which a typed Config refuses."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import pytest

from benchbench.run.schema import register_configs
from benchbench.core.registry import get_plugin_class
from benchbench.run.__main__ import check_overrides
from support.venvs import run_benchbench


def message(axis: str, name: str, option: str) -> str:
    """The line for `option`, which the Config of plugin `name` has not."""
    fields = [f.name for f in dataclasses.fields(get_plugin_class(axis, name).Config)]
    return f"{axis} {name!r} has no option {option!r}; its options: {', '.join(fields)}"


@pytest.mark.parametrize("args, expected", [
    (["detector.rowfrom=3"], ("detector", "lightpointnet_skip", "rowfrom")),  # the default detector
    (["tracker=kalman", "tracker.rowfrom=3"], ("tracker", "kalman", "rowfrom")),
    (["-m", "experiment=tab4", "tracker.th0=1"], ("tracker", "rule_engine", "th0")),  # the preset's first tracker
    (["-m", "detector=lightpointnet,template_line", "detector.weights=w.pt"], ("detector", "template_line", "weights")),
    (["detector=template_line", "detector.canny_low=30", "tracker.th0_mm=2"], None),
    (["+detector.rowfrom=3"], None),  # asks for a new key: the run's own check answers that
])
def test_an_option_the_chosen_config_lacks_is_named_with_its_fields(args: list[str], expected: tuple | None) -> None:
    assert check_overrides(args, register_configs(warn=False)) == (message(*expected) if expected else None)


@pytest.mark.slow
def test_the_command_stops_with_the_one_line(tmp_path: Path) -> None:
    result = run_benchbench(Path(sys.executable), "detector.rowfrom=3", f"output.dir={tmp_path}", cwd=tmp_path)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines == [f"benchbench: {message('detector', 'lightpointnet_skip', 'rowfrom')}"]
    assert "+detector" not in result.stderr and not (tmp_path / "records").exists()
