"""Shared helpers of the library tests: the pipeline guard, cached model loading, series access.

The test models live in tests/library/models/<Domain>Tests.mph, one package per domain,
and are loaded through the Python API of SPEC §4: `mphlang.load(path, "Pkg.Model")`.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
"""The repository root."""
TEST_MODELS = Path(__file__).resolve().parent / "models"
"""Folder of the small test models."""
MODELS = ROOT / "models"
"""Folder of the example models."""


def pipeline_available() -> bool:
    """True once the compiler pipeline exposes `mphlang.load` (SPEC §4)."""
    try:
        import mphlang
    except ImportError:
        return False
    return callable(getattr(mphlang, "load", None))


SKIP_REASON = "the compiler pipeline (mphlang.load) has not landed on this branch yet"

PIPELINE_BUGS: dict[str, str] = {}
"""Known pipeline bugs that keep a physics test from passing, by key: the reason shown when skipped.
(None open: algebraic-interpolation, relation-at-crossing and stiff-reinit are fixed, their
reproductions are in test_pipeline_bugs.py.)"""


def pipeline_bug(key: str):
    """Skip marker for a test held back by the pipeline bug `key` (run it with MPH_LIBRARY_TESTS=1)."""
    import os

    import pytest

    return pytest.mark.skipif(os.environ.get("MPH_LIBRARY_TESTS") != "1", reason=PIPELINE_BUGS[key])


@functools.lru_cache(maxsize=None)
def load(path: str, model: str | None = None):
    """`mphlang.load(path, model)`, compiled once per test session."""
    import mphlang

    return mphlang.load(path, model)


def simulate(file: str, model: str, stop: float, params: dict | None = None, rtol: float = 1e-8):
    """Simulate `model` of tests/library/models/`file` until `stop` with tolerance `rtol`."""
    compiled = load(str(TEST_MODELS / file), model)
    return compiled.simulate(stop=stop, params=dict(params or {}), rtol=rtol)


def simulate_example(relative_path: str, stop: float | None = None, params: dict | None = None,
                     rtol: float = 1e-8):
    """Simulate an example model of models/ (its only model) through the API."""
    compiled = load(str(MODELS / relative_path))
    kwargs = {"params": dict(params or {}), "rtol": rtol}
    if stop is not None:
        kwargs["stop"] = stop
    return compiled.simulate(**kwargs)


def example_result(relative_path: str, stop: float | None = None, params: dict | None = None,
                   rtol: float | None = None):
    """The `SimulationResult` of models/`relative_path`, simulated once per test session.

    With no arguments it is the run `mph simulate FILE` makes (the experiment annotation's
    stop time, tolerance and output interval), so the example-model checks of
    tests/e2e/test_models.py and the library tests share it. Callers must not modify it.
    """
    return _example_result(relative_path, stop, tuple(sorted((params or {}).items())), rtol)


@functools.lru_cache(maxsize=None)
def _example_result(relative_path: str, stop: float | None, params: tuple, rtol: float | None):
    return load(str(MODELS / relative_path)).simulate(stop=stop, params=dict(params), rtol=rtol)


def times(result) -> np.ndarray:
    """The result's time points as a float array."""
    return np.asarray(result.t, dtype=float)


def series(result, name: str) -> np.ndarray:
    """One trajectory as a float array."""
    return np.asarray(result[name], dtype=float)


def value_at(result, name: str, t: float) -> float:
    """Linear interpolation of `name` at time `t` (the last sample at t for event duplicates)."""
    time = times(result)
    values = series(result, name)
    index = int(np.searchsorted(time, t, side="right"))
    if index == 0:
        return float(values[0])
    if index >= len(time) or time[index - 1] == t:
        return float(values[index - 1])
    t0, t1 = time[index - 1], time[index]
    return float(values[index - 1] + (values[index] - values[index - 1]) * (t - t0) / (t1 - t0))


def final(result, name: str) -> float:
    """The last value of a trajectory."""
    return float(series(result, name)[-1])


def assert_relation(actual, desired, rel: float = 1e-6, scale: float | None = None) -> None:
    """Assert an algebraic relation between trajectories to `rel` of the signal's magnitude.

    Results hold state trajectories to the solver tolerance and algebraic ones solved from
    the interpolated states, so relations that are exact in the model hold to about the
    tolerance (1e-8 here), not to round-off: 1e-6 of the largest magnitude
    (or of `scale` when the relation's own values are small against the signal's range).
    """
    actual, desired = np.broadcast_arrays(np.asarray(actual, dtype=float), np.asarray(desired, dtype=float))
    if scale is None:
        scale = max(float(np.abs(desired).max(initial=0.0)), float(np.abs(actual).max(initial=0.0)), 1e-300)
    np.testing.assert_allclose(actual, desired, rtol=0, atol=rel * scale)


def circle_intersection(p, rp, q, rq):
    """Intersection of circles (p, rp) and (q, rq) on the left of p -> q (the linkages' assembly
    branch): the closed-form position of a four-bar's coupler joint."""
    d = np.hypot(q[0] - p[0], q[1] - p[1])
    ex = ((q[0] - p[0]) / d, (q[1] - p[1]) / d)
    along = (rp**2 - rq**2 + d**2) / (2 * d)
    h = np.sqrt(rp**2 - along**2)
    return p[0] + along * ex[0] - h * ex[1], p[1] + along * ex[1] + h * ex[0]
