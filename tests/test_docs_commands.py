"""Every command shown in README.md and docs/ runs: the fenced ```bash blocks, line by line.

The quick ones (help, config printing, listing, reports from the committed records) run in the
default suite; runs, sweeps and training are marked slow. A `pip install` of a folder installs it
into a fresh venv, and the commands after it in the same document run in that venv, so nothing is
installed into the environment under test; `python -m pytest` is this suite, and is skipped.
They run in a scratch folder holding links to the project's folders and a copy of the reference
records (every results/**/records), so that nothing they write lands in the project.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from support.venvs import REPO, make_venv

DOCUMENTS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
QUICK = ("--help", "--cfg job", "benchbench.list", "benchbench.report", "checkpoints show")
"""A command with one of these is quick; every other one is slow."""
LINKED = ("plugins", "examples", "docs", "conf")


def shell_commands(path: Path) -> list[str]:
    """The command lines of the ```bash blocks of a Markdown file (comments and blank lines dropped)."""
    blocks = re.findall(r"^```bash\n(.*?)^```", path.read_text(), flags=re.M | re.S)
    lines = (line.split(" #")[0].strip() for block in blocks for line in block.splitlines())
    return [line for line in lines if line and not line.startswith("#")]


def installed_folders(command: str) -> list[str]:
    """The folders a `pip install [-e] FOLDER ...` command installs (empty for any other command)."""
    argv = shlex.split(command)
    if argv[:2] != ["pip", "install"]:
        return []
    return [arg for arg in argv[2:] if not arg.startswith("-")]


def documented() -> list:
    """One pytest param per documented command, with the folders pip-installed before it in its document."""
    params = []
    for path in DOCUMENTS:
        installs: list[str] = []
        for k, command in enumerate(shell_commands(path)):
            installs = installs + installed_folders(command)
            marks = [] if any(q in command for q in QUICK) else [pytest.mark.slow]
            if command.startswith("python -m pytest"):
                marks.append(pytest.mark.skip(reason="the test suite itself"))
            params.append(pytest.param(command, tuple(installs), id=f"{path.name}:{k}", marks=marks))
    return params


@pytest.fixture
def scratch(tmp_path: Path) -> Path:
    for name in LINKED:
        (tmp_path / name).symlink_to(REPO / name)
    for records in (REPO / "results").glob("**/records"):
        shutil.copytree(records, tmp_path / records.relative_to(REPO))
    return tmp_path


def test_the_documents_show_commands() -> None:
    assert len(shell_commands(REPO / "README.md")) >= 8


@pytest.mark.parametrize(("command", "installs"), documented())
def test_a_documented_command_runs(command: str, installs: tuple[str, ...], scratch: Path) -> None:
    python = Path(sys.executable)
    if installs:
        python = make_venv(scratch / "venv", *(REPO / folder for folder in installs))
    if installed_folders(command):
        return  # the install itself: make_venv has done it, and raises where it fails
    argv = shlex.split(command)
    assert argv[0] in ("python", "benchbench"), f"not a benchbench command: {command}"
    argv[0:1] = [str(python)] if argv[0] == "python" else [str(python.with_name("benchbench"))]
    result = subprocess.run(argv, cwd=scratch, capture_output=True, text=True, timeout=3600)
    assert result.returncode == 0, f"{command}\n{result.stdout[-2000:]}\n{result.stderr[-3000:]}"
