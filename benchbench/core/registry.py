"""Plugin discovery through entry points: finding (metadata only) is separate from loading (import).

A plugin that fails to import, is not the right kind of class, or breaks its contract (a missing
abstract method, a method taking other arguments than its contract: benchbench.core.plugin_check)
is reported with its distribution and error; the others still load. Two distributions registering one name in one
group is an error naming both.
"""

from __future__ import annotations

import importlib.metadata as metadata
from dataclasses import dataclass

from benchbench.core.contracts import (
    Backend,
    Corruption,
    Dataset,
    Detector,
    Plugin,
    PluginConfig,
    Refiner,
    RoiLocator,
    Tracker,
)
from benchbench.core.plugin_check import contract_problems

AXES: dict[str, tuple[str, type[Plugin]]] = {
    "dataset": ("benchbench.datasets", Dataset),
    "detector": ("benchbench.detectors", Detector),
    "refiner": ("benchbench.refiners", Refiner),
    "tracker": ("benchbench.trackers", Tracker),
    "corruption": ("benchbench.corruptions", Corruption),
    "roi": ("benchbench.roi", RoiLocator),
    "backend": ("benchbench.backends", Backend),
}
"""Config group name -> (entry-point group, base class its plugins derive from)."""
PIPELINE_AXES: tuple[str, ...] = ("dataset", "corruption", "roi", "detector", "refiner", "backend", "tracker")
"""The axes in the order data flows through them."""


class PluginError(Exception):
    """A plugin cannot be found or loaded; the message names it and says what is wrong."""


class DuplicatePluginError(PluginError):
    """Two distributions register the same name in one group."""


class UnknownPluginError(PluginError):
    """A name that no installed plugin has."""


@dataclass(frozen=True)
class PluginRef:
    """A plugin found in the metadata, not yet imported."""

    axis: str
    name: str
    value: str
    distribution: str
    version: str

    @property
    def group(self) -> str:
        """The entry-point group it was found in."""
        return AXES[self.axis][0]

    def describe(self) -> str:
        """'detector lightpointnet (benchbench 0.1.0)'."""
        return f"{self.axis} {self.name!r} ({self.distribution} {self.version})"


@dataclass
class LoadedPlugin:
    """The outcome of importing one plugin: its class, or the error that stopped it."""

    ref: PluginRef
    cls: type[Plugin] | None = None
    error: str | None = None


def find_plugins(axis: str | None = None) -> list[PluginRef]:
    """Every plugin registered for one axis (or all axes), from metadata alone, sorted by name."""
    axes = [axis] if axis else list(AXES)
    found: list[PluginRef] = []
    for ax in axes:
        if ax not in AXES:
            raise UnknownPluginError(f"unknown axis {ax!r}; axes: {', '.join(AXES)}")
        by_name: dict[str, PluginRef] = {}
        for ep in metadata.entry_points(group=AXES[ax][0]):
            dist = ep.dist
            ref = PluginRef(
                axis=ax,
                name=ep.name,
                value=ep.value,
                distribution=dist.name if dist else "?",
                version=dist.version if dist else "?",
            )
            seen = by_name.get(ep.name)
            # The same distribution can be seen twice on sys.path (e.g. an editable install
            # beside a build folder): only different distributions clash.
            if seen and seen.distribution != ref.distribution:
                raise DuplicatePluginError(
                    f"{ax} {ep.name!r} is registered twice in group {AXES[ax][0]!r}: by "
                    f"{seen.distribution} {seen.version} ({seen.value}) and by "
                    f"{ref.distribution} {ref.version} ({ref.value}); uninstall one of them"
                )
            by_name[ep.name] = ref
        found.extend(sorted(by_name.values(), key=lambda r: r.name))
    return found


def load_plugin(ref: PluginRef) -> LoadedPlugin:
    """Import one plugin and check it is a class of its axis with a Config dataclass that fulfils its contract."""
    base = AXES[ref.axis][1]
    try:
        obj = metadata.EntryPoint(name=ref.name, value=ref.value, group=ref.group).load()
    except Exception as exc:  # any import-time failure of third-party code is reported, not raised
        return LoadedPlugin(ref, error=f"{type(exc).__name__}: {exc}")
    if not (isinstance(obj, type) and issubclass(obj, base)):
        return LoadedPlugin(ref, error=f"{ref.value} is not a subclass of benchbench.core.contracts.{base.__name__}")
    config_cls = getattr(obj, "Config", None)
    if not (isinstance(config_cls, type) and issubclass(config_cls, PluginConfig)):
        return LoadedPlugin(ref, error=f"{ref.value}.Config is not a dataclass derived from PluginConfig")
    problems = contract_problems(obj, base)
    if problems:
        return LoadedPlugin(ref, error=f"{ref.value} breaks its contract: {'; '.join(problems)}")
    return LoadedPlugin(ref, cls=obj)


def load_plugins(axis: str | None = None) -> list[LoadedPlugin]:
    """Find and import every plugin of one axis (or all); failures are kept, with their errors."""
    return [load_plugin(ref) for ref in find_plugins(axis)]


def names(axis: str) -> list[str]:
    """Names of the plugins registered for one axis."""
    return [ref.name for ref in find_plugins(axis)]


def find_plugin(axis: str, name: str) -> PluginRef:
    """The entry point of one plugin by name, with its distribution; a clear error if unknown."""
    refs = {ref.name: ref for ref in find_plugins(axis)}
    if name not in refs:
        raise UnknownPluginError(unknown_name_message(axis, name, sorted(refs)))
    return refs[name]


def get_plugin_class(axis: str, name: str) -> type[Plugin]:
    """The class of one plugin by name; a clear error if unknown or broken."""
    loaded = load_plugin(find_plugin(axis, name))
    if loaded.cls is None:
        raise PluginError(f"{loaded.ref.describe()} failed to load: {loaded.error}")
    return loaded.cls


def unknown_name_message(axis: str, name: str, available: list[str]) -> str:
    """One line: the unknown name and the names that exist."""
    return f"unknown {axis} {name!r}; available: {', '.join(available) or '(none installed)'}"
