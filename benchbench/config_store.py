"""Every loadable plugin's defaults in Hydra's ConfigStore, so that `AXIS=NAME AXIS.OPTION=VALUE` composes."""

from __future__ import annotations

import sys

from hydra.core.config_store import ConfigStore

from benchbench.core.config import plugin_node
from benchbench.core.registry import LoadedPlugin, load_plugins


def store_plugin_configs(warn: bool = True) -> list[LoadedPlugin]:
    """Store the defaults of every loadable plugin in Hydra's ConfigStore, under its axis; `warn`: name on stderr
    those that fail to load."""
    store = ConfigStore.instance()
    loaded = load_plugins()
    for plugin in loaded:
        if plugin.cls is not None:
            try:
                store.store(group=plugin.ref.axis, name=plugin.ref.name, node=plugin_node(plugin.cls, plugin.ref.name))
            except Exception as exc:  # omegaconf's errors of a Config it cannot type: that plugin is broken, not the run
                plugin.cls, plugin.error = None, f"its Config is not a valid config ({type(exc).__name__}: {first_line(exc)})"
        if plugin.cls is None and warn:
            print(f"benchbench: {plugin.ref.describe()} failed to load: {plugin.error}", file=sys.stderr)
    return loaded


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message (omegaconf's run on with full_key and object_type lines)."""
    return (str(exc).strip().splitlines() or [""])[0]
