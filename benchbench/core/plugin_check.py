"""Whether a plugin class fulfils its contract (benchbench.core.contracts), checked when the registry loads it.

As pluggy checks a hook implementation against its spec when it registers, a plugin is refused at
load, naming what it lacks, rather than failing at the first call of a method it does not have or
takes otherwise: every abstract method of its axis' base class must be written, and every method
of the contract it overrides, and of an ability it has (`HasWeights`, `TrainableRoi`), must take
the arguments the framework calls it with.
"""

from __future__ import annotations

import inspect
from typing import Any, Callable, Iterator

from benchbench.core.contracts import HasWeights, Plugin, TrainableRoi

ABILITIES: tuple[type, ...] = (HasWeights, TrainableRoi)
"""The optional abilities a plugin has where it has all of their methods."""
CALLED_DUNDERS: frozenset[str] = frozenset({"__init__", "__call__", "__len__", "__iter__"})
"""The special methods of the contracts that the framework calls (cls(config), corruption(...), len(), iteration)."""
EXTRA_KEYWORDS: dict[tuple[str, str], str] = {("update", "wants_frames"): "frame"}
"""(method, class flag) -> a keyword the framework passes to that method where the class sets the flag."""


def contract_problems(cls: type[Plugin], base: type[Plugin]) -> list[str]:
    """What a plugin class lacks, or takes otherwise than its contract says, one line each; [] for a class that conforms."""
    missing = sorted(getattr(cls, "__abstractmethods__", ()))
    problems = [f"does not implement {name}() of {owner(cls, name)}" for name in missing]
    specs = dict(contract_methods(base))
    for ability in ABILITIES:
        methods = dict(protocol_methods(ability))
        if all(hasattr(cls, name) for name in methods):
            specs.update({name: (spec, ability) for name, spec in methods.items()})
    for name, (spec, declared_by) in sorted(specs.items()):
        if name in missing:
            continue
        problem = signature_problem(cls, name, spec, declared_by)
        if problem:
            problems.append(problem)
    return problems


def contract_methods(base: type[Plugin]) -> Iterator[tuple[str, tuple[Callable[..., Any], type]]]:
    """Every method the framework may call on a plugin of `base`, with the contract class declaring it."""
    for klass in reversed(base.__mro__):
        if not (isinstance(klass, type) and issubclass(klass, Plugin)):
            continue
        for name, value in vars(klass).items():
            if inspect.isfunction(value) and (not name.startswith("_") or name in CALLED_DUNDERS):
                yield name, (value, klass)


def protocol_methods(protocol: type) -> Iterator[tuple[str, Callable[..., Any]]]:
    """The methods a protocol declares."""
    for name, value in vars(protocol).items():
        if inspect.isfunction(value) and not name.startswith("_"):
            yield name, value


def owner(cls: type, name: str) -> str:
    """'benchbench.core.contracts.Detector': the class that declares an abstract method the class lacks."""
    declaring = next(klass for klass in reversed(cls.__mro__) if name in vars(klass))
    return f"{declaring.__module__}.{declaring.__qualname__}"


def signature_problem(cls: type, name: str, spec: Callable[..., Any], declared_by: type) -> str | None:
    """Why the class's `name` cannot be called as its contract calls it, or None where it can (or is the contract's own)."""
    static = inspect.getattr_static(cls, name)
    if static is spec:
        return None
    where = f"{declared_by.__module__}.{declared_by.__qualname__}.{name}{inspect.signature(spec)}"
    implementation = getattr(cls, name)
    if not callable(implementation):
        return f"{name} is a {type(static).__name__}, not the method {where}"
    try:
        signature = inspect.signature(implementation)
    except (TypeError, ValueError):  # a builtin without a readable signature: nothing to check
        return None
    positional, keywords = call_arguments(spec)
    flag_keywords = {keyword for (method, flag), keyword in EXTRA_KEYWORDS.items()
                     if method == name and getattr(cls, flag, False)}
    keywords |= flag_keywords
    bound_to_class = isinstance(static, (staticmethod, classmethod))
    arguments = positional if bound_to_class else ["self", *positional]
    try:
        signature.bind(*arguments, **dict.fromkeys(keywords))
    except TypeError as exc:
        extra = f" and {', '.join(sorted(flag_keywords))}=" if flag_keywords else ""
        return f"{name}{signature} cannot be called as {where}{extra} is called: {exc}"
    return None


def call_arguments(spec: Callable[..., Any]) -> tuple[list[str], set[str]]:
    """The arguments a contract method is called with: its positional parameters (self left out) by position, its
    keyword-only ones by name."""
    parameters = list(inspect.signature(spec).parameters.values())[1:]
    positional = [p.name for p in parameters if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    keywords = {p.name for p in parameters if p.kind is p.KEYWORD_ONLY}
    return positional, keywords
