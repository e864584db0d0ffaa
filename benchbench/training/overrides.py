"""KEY=VALUE command lines onto a training command's config dataclass (Hydra's override grammar for values).

`GROUP=NAME` picks a whole node (a plugin's Config, a profile); `GROUP.KEY=VALUE` and `KEY=VALUE` then
change one value, checked against the dataclasses' field types.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence, TypeVar

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from benchbench.core.config import plugin_node
from benchbench.core.registry import get_plugin_class, names

T = TypeVar("T")


@dataclass(frozen=True)
class Group:
    """A config field chosen by name (`FIELD=NAME`) before its keys are changed."""

    default: str
    node: Callable[[str], Any]
    """The node of a name (a dataclass instance or a typed OmegaConf node); KeyError for an unknown one."""
    choices: Callable[[], list[str]]
    """The names there are."""


def plugin_group(axis: str, default: str, keep: Callable[[str], bool] = lambda name: True) -> Group:
    """The plugins of an axis (those `keep` accepts) as a group."""
    def node(name: str) -> DictConfig:
        if name not in names(axis) or not keep(name):
            raise KeyError(name)
        return plugin_node(get_plugin_class(axis, name), name)

    return Group(default, node, lambda: sorted(n for n in names(axis) if keep(n)))


class OverrideError(ValueError):
    """A command-line override that cannot be applied; its message is one line."""


def parse_overrides(schema: type[T], args: Sequence[str], groups: Mapping[str, Group] | None = None) -> T:
    """The config `args` make of `schema`'s defaults and the groups' defaults, as a `schema` instance."""
    return OmegaConf.to_object(overrides_node(schema, args, groups))  # type: ignore[return-value]


def overrides_node(schema: type, args: Sequence[str], groups: Mapping[str, Group] | None = None) -> DictConfig:
    """The typed OmegaConf node `args` make of `schema` (what --cfg prints)."""
    groups = groups or {}
    try:
        overrides = OverridesParser.create().parse_overrides(list(args))
    except HydraException as exc:
        raise OverrideError(str(exc).splitlines()[0]) from None
    for override in overrides:
        if override.is_sweep_override() or override.is_add() or override.is_delete() or override.package:
            raise OverrideError(f"{override.input_line}: a training command takes KEY=VALUE, one value per key")
    cfg = OmegaConf.structured(schema)
    chosen = {key: group.default for key, group in groups.items()}
    chosen.update({o.key_or_group: o.value() for o in overrides if o.key_or_group in groups})
    for key, name in chosen.items():
        try:
            cfg[key] = groups[key].node(str(name))
        except KeyError:
            raise OverrideError(f"unknown {key} {name!r}; available: {', '.join(groups[key].choices())}") from None
    for override in overrides:
        if override.key_or_group in groups:
            continue
        try:
            OmegaConf.update(cfg, override.key_or_group, override.value(), merge=True)
        except OmegaConfBaseException as exc:
            raise OverrideError(f"{override.input_line}: {str(exc).splitlines()[0]}") from None
    return cfg
