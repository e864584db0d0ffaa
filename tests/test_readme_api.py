"""README's Python API snippet runs as written, in a fresh interpreter from the repository's root."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def api_snippet() -> str:
    """The first python block of README's section 'Python API'."""
    section = REPO.joinpath("README.md").read_text().split("## Python API", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.mark.slow
def test_the_python_api_snippet_runs_as_written(tmp_path: Path) -> None:
    env = {**os.environ, "BENCHBENCH_CACHE": str(tmp_path / "cache")}  # renders its own stills
    result = subprocess.run([sys.executable, "-c", api_snippet()], cwd=REPO, env=env, capture_output=True,
                            text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = result.stdout.splitlines()
    assert "lightpointnet" in lines[0] and "template_line" in lines[0]
    assert 0.0 <= float(lines[1]) <= 1.0
    assert "synthetic_stills" in result.stdout and "bin_0_1.mean3" in result.stdout
