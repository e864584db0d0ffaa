"""The training commands' one config style: KEY=VALUE overrides onto config dataclasses, --help generated from
them and the registry, objectives chosen by the detector class, and a RoI plugin checked before training."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from benchbench.core.registry import get_plugin_class, names
from benchbench.data.augment import AugmentEntry
from benchbench.nn.yolov3_tiny import YoloV3Tiny
from benchbench.train.cli import DETECTOR, REFINER, ROI, command_of, main
from benchbench.train.help import command_help, field_docs
from benchbench.training.detector import detector_config, trainable
from benchbench.training.objectives import OBJECTIVES, HeatmapObjective, LossOptions, objective_of
from benchbench.training.overrides import OverrideError
from benchbench.training.profiles import PROFILES
from benchbench.training.refiner import refiner_config
from benchbench.training.roi import RoiTrainConfig, roi_config, trainable_locator

OPTIONS = LossOptions(sigma=2.0, heatmap_weight=1.0)


def test_overrides_take_hydras_grammar_onto_typed_configs() -> None:
    config = detector_config(["detector=lightpointnet_skip", "profile=budget", "profile.max_minutes=60",
                              "profile.milestones=[0.6,0.88]", "dataset.n_scenes=3000",
                              "augment.entries=[{name:random_crop,p:1.0,severity:[1,5],params:{stay_inside_image:false}}]"])
    assert (config.detector.name, config.profile.epochs, config.profile.max_minutes) == ("lightpointnet_skip", 1000, 60.0)
    assert config.profile.milestones == [0.6, 0.88] and config.dataset.n_scenes == 3000
    assert config.augment.entries == [AugmentEntry("random_crop", 1.0, [1, 5], {"stay_inside_image": False})]
    assert roi_config(["epochs=5", "dataset.seed=3"]).dataset == {"name": "synthetic_stills", "kind": "full", "seed": 3}
    assert refiner_config(["refiner=patch", "patch=80", "max_minutes=40"]).patch == 80


@pytest.mark.parametrize("args, message", [
    (["profile.epochs=many"], r"profile.epochs=many: Value 'many'"),
    (["profile.nope=1"], r"profile.nope=1: Key 'nope' not in 'TrainProfile'"),
    (["detector=template_line"], r"unknown detector 'template_line'; available: blazepose, lightpointnet, lightpointnet_clean, lightpointnet_skip"),
    (["profile=slow"], r"unknown profile 'slow'; available: quick, full, paper, budget"),
    (["seed=0,1"], r"seed=0,1: a training command takes KEY=VALUE, one value per key"),
])
def test_a_wrong_override_is_one_line_naming_it(args: list[str], message: str) -> None:
    with pytest.raises(OverrideError, match=message):
        detector_config(args)


def test_help_lists_every_trainable_detector_and_every_option_with_its_default(capsys: pytest.CaptureFixture) -> None:
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    trainable_detectors = [n for n in sorted(names("detector")) if trainable(n)]
    assert "lightpointnet_skip" in trainable_detectors and "template_line" not in trainable_detectors
    assert f"One of {', '.join(trainable_detectors)}; default lightpointnet." in " ".join(text.split())
    assert "profile=budget" in text and "max_minutes=8.0" in text and "profile.max_minutes=0.0" in text
    for command in (DETECTOR, ROI, REFINER):
        text = command_help(command.usage, command.schema, command.groups, command.examples)
        for option in dataclasses.fields(command.schema):
            assert f"  {option.name}=" in text or f"  {option.name}." in text, option.name
    assert field_docs(RoiTrainConfig)["shift_px"].startswith("Augmentation: random translation")


def test_the_command_is_chosen_by_what_it_trains() -> None:
    assert command_of(["detector=poseresnet"]) is DETECTOR and command_of(["epochs=3", "roi=yolov3_tiny"]) is ROI
    assert command_of(["refiner=patch"]) is REFINER and command_of([]) is DETECTOR


@pytest.mark.parametrize("name", [n for n in names("detector") if trainable(n)])
def test_every_trainable_detector_names_an_objective_its_network_has_what_for(name: str) -> None:
    cls = get_plugin_class("detector", name)
    objective = objective_of(name, cls.objective, OPTIONS)
    net = cls.build_network(cls.Config(name=name))
    objective.check(net, name)
    x, points = torch.zeros(1, 3, 256, 256), torch.full((1, 3, 2), 128.0)
    for stage in objective.stages(PROFILES["quick"]):
        assert torch.isfinite(stage.loss(net, x, points))


def test_an_objective_refuses_a_network_without_what_its_loss_calls() -> None:
    with pytest.raises(TypeError, match=r"detector 'yolo': its network YoloV3Tiny lacks heatmaps"):
        HeatmapObjective(OPTIONS).check(YoloV3Tiny(), "yolo")
    with pytest.raises(ValueError, match=r"names the training objective 'dsnt'; there are blazepose, heatmap, integral"):
        objective_of("x", "dsnt", OPTIONS)
    assert set(OBJECTIVES) == {"integral", "heatmap", "blazepose"}


def test_a_roi_plugin_that_is_not_trainable_is_refused_by_name() -> None:
    with pytest.raises(SystemExit, match=r"roi 'ground_truth' .* is not a trainable RoI: it lacks box_from_resized, "
                                         r"use_network, weights_path"):
        trainable_locator(RoiTrainConfig(roi="ground_truth"))
    assert trainable_locator(RoiTrainConfig()).weights_path().name == "yolov3_tiny.pt"
