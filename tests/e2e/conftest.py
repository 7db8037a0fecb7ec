"""The installed `mph` console script in a subprocess, for one smoke test per command.

Everything else runs the command in-process through the `mph` fixture of tests/conftest.py.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def mph_command() -> list[str]:
    """The installed console script (next to this Python, else on PATH)."""
    script = Path(sys.executable).with_name("mph")
    if script.exists():
        return [str(script)]
    found = shutil.which("mph")
    if found is None:
        pytest.fail("the `mph` command is not installed: run `pip install -e .`")
    return [found]


@pytest.fixture
def mph_subprocess(tmp_path):
    """Run the console script `mph ARGS...` in `tmp_path` with a fresh cache; the CompletedProcess."""
    env = dict(os.environ, MPH_CACHE_DIR=str(tmp_path / "cache"), MPLBACKEND="Agg")
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)

    def run(*args, stdin: str | None = None, timeout: float = 300):
        return subprocess.run(mph_command() + [str(a) for a in args], cwd=tmp_path, env=env,
                              input=stdin, capture_output=True, text=True, timeout=timeout)
    return run
