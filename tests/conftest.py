"""Project-wide pytest options and the fixtures shared by every test folder.

- `example_result(relative, stop=None, params=None, rtol=None)`: an example model of models/
  simulated once per session (no arguments: the run `mph simulate FILE` makes).
- `mph(*args, stdin=None)`: the `mph` command run in this process (`mphlang.cli.main`) in
  `tmp_path`, returning a `subprocess.CompletedProcess`; generated code is cached for the
  whole session, so a model is compiled once however many tests run it. The console script
  itself is tested once per command in tests/e2e/test_cli.py (fixture `mph_subprocess`).
"""

import contextlib
import io
import os
import subprocess
import sys
import traceback

import pytest

# as mphlang/__init__.py does: single-threaded BLAS for small matrices (set before numpy loads)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="rewrite golden files from the current output instead of comparing")
    parser.addoption("--fuzz-n", type=int, default=200,
                     help="mutants run by tests/robust/test_fuzz.py (a long run: --fuzz-n 5000)")
    parser.addoption("--fuzz-seed", type=int, default=18, help="seed of the fuzz mutants (default 18)")


@pytest.fixture(scope="session")
def example_result():
    """`example_result(relative, stop=None, params=None, rtol=None)` -> SimulationResult, once per session."""
    from library_support import example_result as cached_run

    return cached_run


@pytest.fixture(scope="session")
def mph_cache_dir(tmp_path_factory):
    """One generated-code cache for every in-process `mph` run of the session."""
    return tmp_path_factory.mktemp("mph-cache")


def _run_main(argv: list[str], stdin: str | None) -> subprocess.CompletedProcess:
    """`mphlang.cli.main(argv)` with stdin, stdout and stderr as strings, exits as a process's.

    argparse's SystemExit gives the status; an exception that escapes main (only with --debug)
    prints its traceback to stderr and gives status 1, as the interpreter would.
    """
    from mphlang.cli import main

    out, err = io.StringIO(), io.StringIO()
    saved_stdin = sys.stdin
    sys.stdin = io.StringIO(stdin or "")
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = main(argv)
            except SystemExit as stop:
                status = stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
            except Exception:  # what the interpreter does with an uncaught exception
                traceback.print_exc()
                status = 1
    finally:
        sys.stdin = saved_stdin
        _close_figures()
    return subprocess.CompletedProcess(["mph", *argv], status, out.getvalue(), err.getvalue())


def _close_figures() -> None:
    """Close the figures a plotting command left open (a process would exit instead)."""
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")


@pytest.fixture
def mph(tmp_path, monkeypatch, mph_cache_dir):
    """Run `mph ARGS...` in this process with `tmp_path` as the working folder; a CompletedProcess."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPH_CACHE_DIR", str(mph_cache_dir))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)

    def run(*args, stdin: str | None = None):
        return _run_main([str(a) for a in args], stdin)
    return run
