"""--help of a training command, generated from its config dataclass: each field with its default and docstring."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
from typing import Any, Mapping

from benchbench.core.config import command_line_text
from benchbench.training.overrides import Group

WIDTH = 100
"""Characters per line of the help."""


def field_docs(cls: type) -> dict[str, str]:
    """The docstring under each field of a dataclass and of the dataclasses it derives from, on one line each."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        body = ast.parse(textwrap.dedent(inspect.getsource(klass))).body[0].body
        for node, after in zip(body, body[1:]):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and isinstance(after, ast.Expr)
                    and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str)):
                docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def default_of(option: dataclasses.Field) -> Any:
    """A field's default value."""
    if option.default_factory is not dataclasses.MISSING:
        return option.default_factory()
    return option.default


def entry(key: str, doc: str) -> str:
    """One option: the key and its text, wrapped under it where the key is long."""
    indent = " " * 28
    if not doc:
        return f"  {key}"
    if len(key) < 25:
        return textwrap.fill(doc, WIDTH, initial_indent=f"  {key:<25} ", subsequent_indent=indent)
    return f"  {key}\n" + textwrap.fill(doc, WIDTH, initial_indent=indent, subsequent_indent=indent)


def options_help(schema: type, groups: Mapping[str, Group], prefix: str = "") -> list[str]:
    """The lines of every option of `schema`, nested dataclass fields as PREFIX.KEY."""
    docs = field_docs(schema)
    lines = []
    # the command's own options first, then those it shares with the other commands
    inherited = {f.name for base in schema.__mro__[1:] if dataclasses.is_dataclass(base) for f in dataclasses.fields(base)}
    for option in sorted(dataclasses.fields(schema), key=lambda f: f.name in inherited):
        key, doc = prefix + option.name, docs.get(option.name, "")
        if option.name in groups:
            group = groups[option.name]
            lines.append(entry(f"{key}=NAME", f"{doc} One of {', '.join(group.choices())}; default {group.default}."))
            node = group.node(group.default)
            if dataclasses.is_dataclass(node):
                lines += options_help(type(node), {}, f"{key}.")
            continue
        value = default_of(option)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            lines += [entry(f"{key}.KEY=VALUE", doc)] if doc else []
            lines += options_help(type(value), {}, f"{key}.")
            continue
        lines.append(entry(f"{key}={command_line_text(value)}", doc))
    return lines


def presets_help(groups: Mapping[str, Group]) -> list[str]:
    """What each preset of a group of dataclass presets (the profiles) sets, beside the dataclass's defaults."""
    lines = []
    for key, group in groups.items():
        node = group.node(group.default)
        if not dataclasses.is_dataclass(node):
            continue
        base = type(node)()
        for name in group.choices():
            preset = group.node(name)
            changed = [f"{f.name}={command_line_text(getattr(preset, f.name))}" for f in dataclasses.fields(preset)
                       if getattr(preset, f.name) != getattr(base, f.name)]
            lines.append(entry(f"{key}={name}", " ".join(changed) or "the defaults"))
    return lines


def command_help(usage: str, schema: type, groups: Mapping[str, Group], examples: list[str]) -> str:
    """The whole --help text of a command."""
    description = textwrap.fill(" ".join((schema.__doc__ or "").split()), WIDTH)
    parts = [f"usage: {usage}", "", description, "", "options (KEY=VALUE, nested keys as GROUP.KEY=VALUE):",
             *options_help(schema, groups), entry("--cfg", "print the resolved config and exit")]
    presets = presets_help(groups)
    if presets:
        parts += ["", "presets:", *presets]
    parts += ["", "examples:", *(f"  {line}" for line in examples)]
    return "\n".join(parts)
