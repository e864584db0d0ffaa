"""Plugin discovery: built-ins through their entry points; broken and clashing third-party packages."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from support.venvs import EXAMPLE_PLUGIN, make_venv, run_benchbench

from benchbench.core.contracts import Detector, Tracker
from benchbench.core.registry import AXES, PluginError, find_plugins, get_plugin_class, load_plugins


def test_builtins_are_found_through_entry_points():
    refs = {(r.axis, r.name): r for r in find_plugins()}
    for axis, name in [("detector", "lightpointnet"), ("tracker", "rule_engine"), ("corruption", "fog"),
                       ("dataset", "labelme"), ("roi", "yolov3_tiny"), ("backend", "onnxruntime")]:
        assert refs[(axis, name)].distribution == "benchbench"
        assert refs[(axis, name)].group == AXES[axis][0]


def test_every_builtin_loads():
    broken = [f"{p.ref.describe()}: {p.error}" for p in load_plugins() if p.cls is None]
    assert broken == []


def test_loaded_classes_derive_from_their_axis():
    assert issubclass(get_plugin_class("tracker", "none"), Tracker)
    assert issubclass(get_plugin_class("detector", "template_line"), Detector)


def write_package(root: Path, name: str, entry_points: dict[str, dict[str, str]], modules: dict[str, str]) -> Path:
    """A tiny installable package with the given entry points ({group: {name: "module:attr"}})."""
    root.mkdir(parents=True)
    groups = "\n".join(
        f'[project.entry-points."{group}"]\n' + "".join(f'{ep} = "{target}"\n' for ep, target in eps.items())
        for group, eps in entry_points.items()
    )
    (root / "pyproject.toml").write_text(textwrap.dedent(f"""\
        [build-system]
        requires = ["setuptools>=68"]
        build-backend = "setuptools.build_meta"

        [project]
        name = "{name}"
        version = "9.9.9"

        [tool.setuptools]
        py-modules = {sorted(modules)!r}

        """) + groups)
    for module, source in modules.items():
        (root / f"{module}.py").write_text(textwrap.dedent(source))
    return root


def test_broken_plugin_is_listed_with_its_error_and_others_load(tmp_path):
    broken = write_package(
        tmp_path / "broken", "bb-broken-plugin",
        {"benchbench.detectors": {"shattered": "bb_shattered:Detector", "not_a_detector": "bb_wrongtype:Thing"}},
        {"bb_shattered": "raise ImportError('needs libfoo 3')\n", "bb_wrongtype": "class Thing: pass\n"},
    )
    python = make_venv(tmp_path / "venv", EXAMPLE_PLUGIN, broken)
    result = run_benchbench(python, cwd=tmp_path, module="benchbench.list")
    assert result.returncode == 1  # something failed to load, which the exit status says
    lines = {line.split()[1]: line for line in result.stdout.splitlines()[1:]}
    assert "bb-broken-plugin" in lines["shattered"] and "ImportError: needs libfoo 3" in lines["shattered"]
    assert "not a subclass" in lines["not_a_detector"]
    assert lines["example_edges"].rstrip().endswith("ok")
    # the runner refuses the broken one by name, in one line
    run = run_benchbench(python, "detector=shattered", cwd=tmp_path)
    assert run.returncode == 2
    assert "detector 'shattered' (bb-broken-plugin 9.9.9) failed to load: ImportError: needs libfoo 3" in run.stderr


def test_same_name_in_one_group_names_both_distributions(tmp_path):
    clash = write_package(
        tmp_path / "clash", "bb-clashing-plugin",
        {"benchbench.detectors": {"example_edges": "bb_clash:Edges"}},
        {"bb_clash": "from bbexample.detector import StrongestEdges as Edges\n"},
    )
    python = make_venv(tmp_path / "venv", EXAMPLE_PLUGIN, clash)
    result = run_benchbench(python, cwd=tmp_path, module="benchbench.list")
    assert result.returncode == 2
    assert "benchbench-example-plugin" in result.stderr and "bb-clashing-plugin" in result.stderr
    assert "'example_edges'" in result.stderr


CONTRACT_BREAKERS = '''
import numpy as np

from benchbench.core.contracts import Detector, Tracker, TrackStep


class NoPredict(Detector):
    """Forgot predict()."""


class PredictsNothing(Detector):
    def predict(self):
        return np.zeros((0, 3, 2), np.float32)


class NeedsScale(Detector):
    def predict(self, images, scale):
        return np.zeros((len(images), 3, 2), np.float32)


class RenamedButCallable(Detector):
    def predict(self, crops, *rest):
        return np.zeros((len(crops), 3, 2), np.float32)


class BlindFrameTracker(Tracker):
    wants_frames = True

    def reset(self, calibration):
        pass

    def update(self, points, t):
        return TrackStep(points, "accepted")
'''


def installed_distribution(root: Path, name: str, module: str, source: str,
                           entry_points: dict[str, dict[str, str]]) -> Path:
    """A distribution installed into folder `root` as pip leaves one: the module and its .dist-info with entry points."""
    (root / f"{module}.py").write_text(textwrap.dedent(source))
    info = root / f"{name.replace('-', '_')}-1.2.3.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.2.3\n")
    (info / "entry_points.txt").write_text("".join(
        f"[{group}]\n" + "".join(f"{ep} = {target}\n" for ep, target in eps.items()) for group, eps in entry_points.items()))
    return root


def test_a_plugin_breaking_its_contract_is_refused_at_load_naming_plugin_distribution_and_method(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    detectors = {name: f"bb_contracts:{name}" for name in ("NoPredict", "PredictsNothing", "NeedsScale", "RenamedButCallable")}
    monkeypatch.syspath_prepend(str(installed_distribution(
        tmp_path, "bb-contract-breakers", "bb_contracts", CONTRACT_BREAKERS,
        {"benchbench.detectors": detectors, "benchbench.trackers": {"BlindFrameTracker": "bb_contracts:BlindFrameTracker"}})))
    errors = {p.ref.name: (p.ref.distribution, p.error) for p in load_plugins() if p.ref.distribution == "bb-contract-breakers"}
    assert set(errors) == {*detectors, "BlindFrameTracker"}
    assert errors["NoPredict"] == ("bb-contract-breakers", "bb_contracts:NoPredict breaks its contract: does not implement "
                                   "predict() of benchbench.core.contracts.Detector")
    assert "predict(self) cannot be called as benchbench.core.contracts.Detector.predict(self, images" in errors["PredictsNothing"][1]
    assert "missing a required argument: 'scale'" in errors["NeedsScale"][1]
    assert errors["RenamedButCallable"][1] is None  # called by position, as the runner calls it
    assert "unexpected keyword argument 'frame'" in errors["BlindFrameTracker"][1]
    # the built-ins still load, and asking for a broken one names it, its distribution and the method
    assert get_plugin_class("detector", "lightpointnet").__name__ == "LightPointNetDetector"
    with pytest.raises(PluginError, match=r"^detector 'NoPredict' \(bb-contract-breakers 1\.2\.3\) failed to load: .*predict\(\)"):
        get_plugin_class("detector", "NoPredict")


def test_an_ability_is_checked_where_a_plugin_has_it() -> None:
    from benchbench.core.contracts import HasWeights, RoiLocator, TrainableRoi
    from benchbench.core.plugin_check import contract_problems

    yolo = get_plugin_class("roi", "yolov3_tiny")
    assert issubclass(yolo, TrainableRoi) and issubclass(yolo, HasWeights)
    assert contract_problems(yolo, RoiLocator) == []

    class OldTrainable(yolo):
        def box_from_resized(self, image):
            return (0, 0, 1, 1)

    [problem] = contract_problems(OldTrainable, RoiLocator)
    assert problem.startswith("box_from_resized(self, image) cannot be called as "
                              "benchbench.core.contracts.TrainableRoi.box_from_resized(self, image: 'np.ndarray', wh:")
