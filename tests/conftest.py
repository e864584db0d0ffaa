"""Fixtures shared by the tests: a hand-built LabelMe folder and a venv with the example plugin; the speed
benchmarks kept out of the default suite."""

from __future__ import annotations

from pathlib import Path

import pytest

from support.images import write_labelme_folder
from support.venvs import EXAMPLE_PLUGIN, make_venv

BENCHMARKS = Path(__file__).parent / "benchmarks"


def benchmarks_named(config: pytest.Config) -> bool:
    """Whether the command line names tests/benchmarks or a file in it."""
    named = [Path(arg.split("::")[0]).resolve() for arg in config.args]
    return any(path == BENCHMARKS or BENCHMARKS in path.parents for path in named)


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    """tests/benchmarks is collected only where the command line names it (or a file in it): the speed
    measurements take minutes and assert ratios, not behaviour, so `python -m pytest` leaves them out."""
    if collection_path != BENCHMARKS:
        return None
    return not benchmarks_named(config)


def pytest_configure(config: pytest.Config) -> None:
    """The speed benchmarks run in one process: workers side by side would time each other's load."""
    if benchmarks_named(config) and getattr(config.option, "dist", "no") != "no":
        config.option.dist, config.option.numprocesses = "no", 0


@pytest.fixture(scope="session")
def labelme_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A LabelMe folder built by hand: 6 test and 4 train images with three point shapes each."""
    return write_labelme_folder(tmp_path_factory.mktemp("labelme"))


@pytest.fixture(scope="session")
def plugin_python(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The python of a fresh venv with the example plugin package pip-installed."""
    return make_venv(tmp_path_factory.mktemp("venv"), EXAMPLE_PLUGIN)
