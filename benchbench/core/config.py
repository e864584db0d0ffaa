"""Plugin configs: a config node typed by its plugin's Config, checked against its ranges, and the plugin built."""

from __future__ import annotations

import dataclasses
from typing import Any, Iterable

from omegaconf import DictConfig, OmegaConf

from benchbench.core.contracts import Plugin
from benchbench.core.problems import ConfigProblem, raise_if_any
from benchbench.core.registry import PluginError


MAX_BATCH = 4096
"""The most images of one detector call (batch_size, speed.batch): far beyond a CPU's or GPU's useful batch, so
that a value that would need terabytes fails before the run, not at its end."""


def unknown_options(axis: str, node: DictConfig) -> list[ConfigProblem]:
    """Options a run gives its plugin that the plugin's Config has not (`+detector.wieghts=...`, else ignored)."""
    from benchbench.core.registry import get_plugin_class

    options = [option.name for option in dataclasses.fields(get_plugin_class(axis, node.name).Config)]
    return [ConfigProblem(f"{axis}.{key}", node.get(key), f"an option of {axis} {node.name!r}: {', '.join(options)}")
            for key in node if key not in options]


def config_problems(axis: str, config: Any) -> list[ConfigProblem]:
    """A plugin config's values out of range, keyed under its axis."""
    # a third-party Config that is a plain dataclass, not a PluginConfig, has no ranges to check
    check = getattr(config, "check", None)
    return [p.under(axis) for p in check()] if check is not None else []


def option_defaults(axis: str, name: str) -> dict[str, Any]:
    """The default of each option of a plugin's Config, by option name; {} where no such plugin loads here.

    What a record or checkpoint written before an option existed ran at.
    """
    from benchbench.core.registry import get_plugin_class

    try:
        config = get_plugin_class(axis, name).Config
    except PluginError:
        return {}
    defaults = {}
    for option in dataclasses.fields(config):
        if option.default_factory is not dataclasses.MISSING:
            defaults[option.name] = option.default_factory()
        elif option.default is not dataclasses.MISSING:
            defaults[option.name] = option.default
    return defaults


def typed_config(axis: str, cfg: DictConfig | dict[str, Any]) -> Any:
    """The typed config of the plugin a config node names: its Config dataclass with the node merged in."""
    from benchbench.core.registry import get_plugin_class

    node = cfg if isinstance(cfg, DictConfig) else OmegaConf.create(cfg)
    name = node.get("name")
    if not name:
        raise PluginError(f"{axis} config has no 'name'; choose one with {axis}=<name>")
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(get_plugin_class(axis, name).Config), node))


def build_plugin(axis: str, cfg: DictConfig | dict[str, Any]) -> Plugin:
    """Instantiate the plugin a config node names, with that node as its typed config, once its values are in range."""
    from benchbench.core.registry import get_plugin_class

    config = typed_config(axis, cfg)
    raise_if_any(config_problems(axis, config))
    return get_plugin_class(axis, config.name)(config)


def unknown_option_message(axis: str, names: Iterable[str], option: str) -> str | None:
    """One line for an AXIS.OPTION=VALUE whose option the Config of a chosen plugin lacks, naming its fields.

    Hydra would advise appending it (+AXIS.OPTION=VALUE), which a typed Config refuses; None where every
    chosen plugin has the option (or none loads here: that is reported elsewhere).
    """
    from benchbench.core.registry import get_plugin_class

    for name in names:
        try:
            config = get_plugin_class(axis, name).Config
        except PluginError:
            continue
        fields = [f.name for f in dataclasses.fields(config)]
        if option not in fields:
            return f"{axis} {name!r} has no option {option!r}; its options: {', '.join(fields)}"
    return None


def plugin_node(cls: type[Plugin], name: str) -> DictConfig:
    """A plugin class's Config defaults as a typed config node with its entry-point name filled in."""
    node = OmegaConf.structured(cls.Config)
    node.name = name
    return node


def command_line_text(value: Any) -> str:
    """A value as it is written on the command line."""
    if dataclasses.is_dataclass(value):
        return getattr(value, "name", type(value).__name__)
    if isinstance(value, str):
        return value or "''"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return "[" + ",".join(command_line_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{command_line_text(v)}" for k, v in value.items()) + "}"
    return str(value)
