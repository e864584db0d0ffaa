"""The layers of benchbench, read from its source: programs apart, no import circle, a torch-free kernel.

Every `import` and `from ... import` of every module counts, those inside functions and under
TYPE_CHECKING included: a late import is still an arrow between two modules.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import benchbench

ROOT = Path(benchbench.__file__).resolve().parent
PROGRAM_PACKAGES: tuple[str, ...] = ("run", "report", "train", "plots")
"""Packages that are commands (python -m benchbench.<name>) and nothing else."""
COMMAND_MODULES: dict[str, str] = {"benchbench.data.__main__": "data", "benchbench.__main__": "run"}
"""Command modules of library packages, by the program they are: `python -m benchbench` is the runner."""
KERNEL_BANS: tuple[str, ...] = ("torch", "hydra")


def module_of(path: Path) -> str:
    """The dotted name of a source file of benchbench."""
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES: dict[str, Path] = {module_of(path): path for path in sorted(ROOT.rglob("*.py"))}


def is_package(name: str) -> bool:
    """Whether a module name is a package (its __init__.py)."""
    return MODULES.get(name, Path()).name == "__init__.py"


@cache
def imported(name: str) -> tuple[frozenset[str], frozenset[str]]:
    """The benchbench modules one module imports, and the top-level names of everything else it imports."""
    tree = ast.parse(MODULES[name].read_text(encoding="utf-8"))
    package = name if is_package(name) else name.rpartition(".")[0]
    found: set[str] = set()
    outside: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            # `from a import b` imports the module a.b where there is one, else a name of a
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base for alias in node.names]
        else:
            continue
        for target in targets:
            if target.split(".")[0] == "benchbench":
                while target not in MODULES:  # `import benchbench.core.frames.x`: the deepest module named
                    target = target.rpartition(".")[0]
                found.add(target)
            else:
                outside.add(target.split(".")[0])
    return frozenset(found - {name}), frozenset(outside)


def program_of(name: str) -> str | None:
    """The program a module belongs to, or None for library code."""
    if name in COMMAND_MODULES:
        return COMMAND_MODULES[name]
    parts = name.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in PROGRAM_PACKAGES else None


def test_the_walk_sees_function_level_and_relative_imports():
    runner, _ = imported("benchbench.run.__main__")
    # imported inside main(): the walk would miss it if it read module-level statements only
    assert "benchbench.run.runner" in runner
    assert "benchbench.core.registry" in runner
    assert program_of("benchbench.data.__main__") == "data" and program_of("benchbench.data.video") is None


def test_no_program_imports_another_and_no_library_imports_a_program():
    arrows = []
    for name in MODULES:
        mine = program_of(name)
        for target in imported(name)[0]:
            theirs = program_of(target)
            if theirs is not None and theirs != mine:
                arrows.append(f"{name} ({mine or 'library'}) -> {target} ({theirs})")
    assert not arrows, "imports of another program's modules:\n" + "\n".join(sorted(arrows))


def test_no_import_circle_between_modules():
    graph = {name: sorted(imported(name)[0]) for name in MODULES}
    circles: list[list[str]] = []
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(name: str) -> None:
        state[name] = 1
        path.append(name)
        for target in graph[name]:
            if state.get(target) == 1:
                circles.append(path[path.index(target):] + [target])
            elif target not in state:
                visit(target)
        path.pop()
        state[name] = 2

    for name in graph:
        if name not in state:
            visit(name)
    assert not circles, "import circles:\n" + "\n".join(" -> ".join(c) for c in circles)


def test_the_kernel_imports_neither_torch_nor_hydra():
    kernel = [name for name in MODULES if name == "benchbench.core" or name.startswith("benchbench.core.")]
    assert "benchbench.core.contracts" in kernel
    banned = {name: sorted(set(imported(name)[1]) & set(KERNEL_BANS)) for name in kernel}
    assert not {name: bans for name, bans in banned.items() if bans}
