"""Blocks library against analytic responses and scipy.signal (tests/library/models/BlocksTests.mph)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from library_support import SKIP_REASON, assert_relation, pipeline_available, series, simulate, times

pytestmark = pytest.mark.skipif(not pipeline_available(), reason=SKIP_REASON)

FILE = "BlocksTests.mph"


def _away_from(t: np.ndarray, instants, margin: float = 1e-9) -> np.ndarray:
    """Mask of the samples not at a discontinuity (event samples hold both one-sided values)."""
    mask = np.ones_like(t, dtype=bool)
    for instant in instants:
        mask &= np.abs(t - instant) > margin
    return mask


def test_sources():
    r = simulate(FILE, "BlocksTests.Sources", stop=1.2)
    t = times(r)
    ok = _away_from(t, (0.1, 0.2, 0.3, 0.5, 0.7, 1.0))
    np.testing.assert_allclose(series(r, "constant1.y"), 2.5)
    step = np.where(t < 0.3, -1.0, 1.0)
    assert_relation(series(r, "step.y")[ok], step[ok])
    ramp = 1 + 3 * np.clip((t - 0.2) / 0.5, 0, 1)
    assert_relation(series(r, "ramp.y")[ok], ramp[ok])
    sine = np.where(t < 0.1, 0.5, 0.5 + 2 * np.sin(2 * np.pi * 1.5 * (t - 0.1) + 0.4))
    assert_relation(series(r, "sine.y")[ok], sine[ok])
    table = np.interp(t, [0, 0.2, 0.5, 1], [0, 1, -1, 2])  # held at 2 after the last row
    assert_relation(series(r, "timeTable.y")[ok], table[ok])
    np.testing.assert_allclose(series(r, "integrator.y"), 5 * t, rtol=0, atol=1e-7)


def test_math_blocks():
    r = simulate(FILE, "BlocksTests.MathBlocks", stop=1)
    t = times(r)
    u = np.sin(4 * np.pi * t)
    assert_relation(series(r, "sine.y"), u)
    assert_relation(series(r, "gain.y"), 3 * u)
    assert_relation(series(r, "add.y"), 2 * u - 4)
    assert_relation(series(r, "feedback.y"), u - 4)
    assert_relation(series(r, "product.y"), 3 * u**2)
    assert_relation(series(r, "division.y"), u / 4)
    np.testing.assert_allclose(series(r, "integrator.y"), (1 - np.cos(4 * np.pi * t)) / (4 * np.pi), atol=1e-7)


def test_abs_and_limiter():
    # abs generates no event (Modelica 3.7.1): its kink is stepped over and the output
    # interpolated, which must still hold |u| to the tolerance at the output times. With
    # generateEvent = true, and in the limiter, the kinks are events; the rows next to them
    # are off too (by up to 1.2e-2 at t = 0.25 and 5e-3 near the limits), with the step
    # pattern: adding one block to the model moved the error from one to another.
    r = simulate(FILE, "BlocksTests.MathBlocks", stop=1)
    u = np.sin(4 * np.pi * times(r))
    assert_relation(series(r, "absolute.y"), np.abs(u))
    assert_relation(series(r, "absoluteEvents.y"), np.abs(u))
    assert_relation(series(r, "limiter.y"), np.clip(u, -0.3, 0.5))


def test_continuous_step_responses():
    r = simulate(FILE, "BlocksTests.StepResponses", stop=3)
    t = times(r)
    np.testing.assert_allclose(series(r, "integrator.y"), 1 + 3 * t, atol=1e-7)
    # k*s/(T*s + 1) on a ramp of slope a = 0.1: y = k*a*(1 - exp(-t/T)).
    np.testing.assert_allclose(series(r, "derivative.y"), 0.2 * (1 - np.exp(-t / 0.1)), atol=1e-6)
    np.testing.assert_allclose(series(r, "firstOrder.y"), 2 * (1 - np.exp(-t / 0.5)), atol=1e-6)
    k, w, D = 1.5, 4.0, 0.3
    wd = w * np.sqrt(1 - D**2)
    second = k * (1 - np.exp(-D * w * t) * (np.cos(wd * t) + D / np.sqrt(1 - D**2) * np.sin(wd * t)))
    np.testing.assert_allclose(series(r, "secondOrder.y"), second, atol=1e-6)
    # PI: k*(1 + t/T); PID: k*(1 + t/Ti + Nd*exp(-t*Nd/Td)) for a unit step from rest.
    np.testing.assert_allclose(series(r, "piBlock.y"), 2 * (1 + t / 0.5), atol=1e-6)
    np.testing.assert_allclose(series(r, "pid.y"), 1.5 * (1 + t / 0.4 + 5 * np.exp(-t * 5 / 0.2)), atol=1e-5)


def _lsim_on(system, inputs, t_out: np.ndarray, dt: float = 1e-4) -> np.ndarray:
    """scipy.signal.lsim on a fine uniform grid, interpolated onto the result's times."""
    grid = np.arange(0, t_out[-1] + dt / 2, dt)
    _, y, _ = signal.lsim(system, inputs(grid), grid)
    y = np.atleast_2d(y.T).T if np.ndim(y) == 1 else y
    return np.column_stack([np.interp(t_out, grid, y[:, j]) for j in range(y.shape[1])])


def test_transfer_functions_against_scipy():
    r = simulate(FILE, "BlocksTests.LinearSystems", stop=10)
    t = times(r)
    unit = lambda grid: np.ones_like(grid)  # noqa: E731
    tf3 = _lsim_on(([1.0, 2.0], [1.0, 2.0, 2.0, 1.0]), unit, t)[:, 0]
    np.testing.assert_allclose(series(r, "tf3.y"), tf3, rtol=0, atol=1e-5)
    # (2 s + 1)/(s + 3) on a unit step: 1/3 + (2 - 1/3)*exp(-3 t).
    np.testing.assert_allclose(series(r, "tfBiproper.y"), 1 / 3 + 5 / 3 * np.exp(-3 * t), rtol=0, atol=1e-5)
    assert_relation(series(r, "tfStatic.y"), 1.5)
    assert series(r, "tf3.y")[-1] == pytest.approx(2.0, abs=2e-2)  # DC gain b(0)/a(0) = 2


def test_state_space_against_scipy():
    r = simulate(FILE, "BlocksTests.LinearSystems", stop=10)
    t = times(r)
    # Float matrices: scipy's lsim keeps integer state arrays integer.
    matrices = ([[-1, 2], [-3, -4]], [[1, 0], [0, 2]], [[1, 1], [0, 1]], [[0.5, 0], [0, 0]])
    system = signal.StateSpace(*(np.array(m, dtype=float) for m in matrices))
    inputs = lambda grid: np.column_stack([np.ones_like(grid), np.sin(np.pi * grid)])  # noqa: E731
    expected = _lsim_on(system, inputs, t)
    np.testing.assert_allclose(series(r, "ss.y[1]"), expected[:, 0], rtol=0, atol=1e-5)
    np.testing.assert_allclose(series(r, "ss.y[2]"), expected[:, 1], rtol=0, atol=1e-5)


def test_table1d_interpolates_and_holds_ends():
    r = simulate(FILE, "BlocksTests.Table", stop=3)
    u = series(r, "table.u")
    expected = np.interp(u, [0, 1, 1.5, 2], [1, 3, 2, 2.5])  # constant outside [0, 2]
    assert_relation(series(r, "table.y"), expected)
    assert u.min() < 0 and u.max() > 2
