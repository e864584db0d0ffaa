"""Fresh virtual environments with packages pip-installed, and running benchbench in them."""

from __future__ import annotations

import os
import site
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
EXAMPLE_PLUGIN = REPO / "examples" / "benchbench-example-plugin"


def _visible_packages(env_dir: Path, hide: tuple[str, ...]) -> Path:
    """A folder of links to this environment's installed packages, less those whose names start with `hide`."""
    folder = env_dir / "outer-packages"
    folder.mkdir(parents=True, exist_ok=True)
    sources = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()])
    for source in map(Path, sources):
        if not source.is_dir():
            continue
        for entry in source.iterdir():
            name = entry.name.lower().replace("-", "_")
            if any(name.startswith(h) for h in hide) or (folder / entry.name).exists():
                continue
            (folder / entry.name).symlink_to(entry)
    return folder


def make_venv(env_dir: Path, *packages: Path, hide: tuple[str, ...] = ()) -> Path:
    """A fresh venv that sees this environment's packages (less `hide`), with the given packages pip-installed.

    It works from any environment, a venv or not: the new venv gets its own site-packages and a
    .pth line that adds this environment's packages after them (processing their .pth files), so
    what is installed into it comes first and nothing it installs touches this environment.
    """
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    purelib = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             check=True, capture_output=True, text=True).stdout.strip()
    outer = _visible_packages(env_dir, tuple(h.lower() for h in hide)) if hide else None
    dirs = [str(outer)] if outer else list(dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]))
    lines = "".join(f"import site; site.addsitedir({d!r})\n" for d in dirs)
    (Path(purelib) / "zz_outer_environment.pth").write_text(lines)
    if packages:
        # pip's --python installs into the venv with this environment's pip; the build backend
        # (setuptools and wheel, the dev extras) comes from this environment too
        subprocess.run(
            [sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-deps",
             "--no-build-isolation", *map(str, packages)],
            check=True,
        )
    return python


def run_benchbench(python: Path, *args: str, cwd: Path, module: str = "benchbench") -> subprocess.CompletedProcess:
    """Run `python -m <module> args` in cwd, capturing its output."""
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([str(python), "-m", module, *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=600)
