"""Blocks.Table2D, MatrixGain and BandLimitedIntegrator (tests/library/models/BlocksControlTests.mph).

The tables are compared with independent interpolants built from scipy (RegularGridInterpolator
for bilinear; CubicHermiteSpline row by row, then along u1, with finite-difference node slopes,
for the bicubic), the matrix gain with numpy, the band-limited integrator with the closed-form
responses of k*s/(s + w)^2.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, RegularGridInterpolator

from library_support import SKIP_REASON, TEST_MODELS, assert_relation, load, pipeline_available, series, simulate, times

pytestmark = pytest.mark.skipif(not pipeline_available(), reason=SKIP_REASON)

FILE = "BlocksControlTests.mph"
DATA = np.array([[0, -1, 0, 0.5, 2], [0, 0, 1, 4, 3], [1, 1, 2, 5, 0], [3, 0, 0, 0, 1], [4, 2, 2, 1, 1]], float)


def _fd_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Node slopes of the table's cubic: central differences inside, one-sided at the ends."""
    m = np.empty_like(y)
    m[1:-1] = (y[2:] - y[:-2]) / (x[2:] - x[:-2])
    m[0], m[-1] = (y[1] - y[0]) / (x[1] - x[0]), (y[-1] - y[-2]) / (x[-1] - x[-2])
    return m


def _bicubic(table: np.ndarray, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    """The tensor-product Hermite interpolant, one point at a time, inputs clamped to the grid."""
    x1, x2, values = table[1:, 0], table[0, 1:], table[1:, 1:]
    rows = [CubicHermiteSpline(x2, v, _fd_slopes(x2, v)) for v in values]
    out = []
    for a, b in zip(np.clip(u1, x1[0], x1[-1]), np.clip(u2, x2[0], x2[-1])):
        column = np.array([row(b) for row in rows])
        out.append(CubicHermiteSpline(x1, column, _fd_slopes(x1, column))(a))
    return np.array(out)


def _bilinear(table: np.ndarray, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    x1, x2 = table[1:, 0], table[0, 1:]
    points = np.column_stack([np.clip(u1, x1[0], x1[-1]), np.clip(u2, x2[0], x2[-1])])
    return RegularGridInterpolator((x1, x2), table[1:, 1:])(points)


@pytest.fixture(scope="module")
def tables():
    return simulate(FILE, "BlocksControlTests.Tables", stop=4)


def test_table2d_matches_scipy_and_holds_the_border(tables):
    u1, u2 = series(tables, "linear.u1"), series(tables, "linear.u2")
    assert u1.min() < 0 and u1.max() > 4 and u2.min() < -1 and u2.max() > 2  # the path leaves the grid
    assert_relation(series(tables, "linear.y"), _bilinear(DATA, u1, u2), rel=1e-12)
    # CubicHermiteSpline is C1 by construction, so this equality is also the smoothness test.
    assert_relation(series(tables, "cubic.y"), _bicubic(DATA, u1, u2), rel=1e-12)


def test_table2d_reproduces_a_bilinear_function_in_both_modes(tables):
    u1 = np.clip(series(tables, "linear.u1"), 0, 4)
    u2 = np.clip(series(tables, "linear.u2"), -1, 2)
    exact = 1 + 2 * u1 - u2 + 0.5 * u1 * u2
    assert_relation(series(tables, "linearExact.y"), exact, rel=1e-12)
    assert_relation(series(tables, "cubicExact.y"), exact, rel=1e-12)


def test_matrix_gain():
    r = simulate(FILE, "BlocksControlTests.Gains", stop=2)
    t = times(r)
    K = np.array([[1, 2, 0, -1], [0.5, 0, 3, 0], [-2, 1, 1, 1]], float)
    u = np.array([a * np.sin(2 * np.pi * f * t) for a, f in zip((1, 2, 3, 4), (0.5, 1, 1.5, 2))])
    for i, expected in enumerate(K @ u, start=1):
        assert_relation(series(r, f"gain.y[{i}]"), expected)


def test_band_limited_integrator():
    r = simulate(FILE, "BlocksControlTests.Integrators", stop=20)
    t = times(r)
    # Step: k*s/(s + w)^2 * 1/s = k/(s + w)^2, so y = k*t*exp(-w*t), back to 0 (no drift).
    w = 2 * np.pi * 0.5
    np.testing.assert_allclose(series(r, "onStep.y"), 3 * t * np.exp(-w * t), rtol=0, atol=1e-6)
    # Sine of 2 Hz, ten times f_cut: after the transient (t*exp(-w*t) < 1e-9 for t > 19 s) the
    # output is |H| sin(W t + arg H), |H| = W/(W^2 + w^2), arg H = pi/2 - 2*atan(W/w): close to
    # the integral -cos(W t)/W of the input.
    w, W = 2 * np.pi * 0.2, 2 * np.pi * 2.0
    late = t > 19
    H = 1j * W / (1j * W + w) ** 2
    expected = np.abs(H) * np.sin(W * t[late] + np.angle(H))
    np.testing.assert_allclose(series(r, "onSine.y")[late], expected, rtol=0, atol=1e-6)
    assert np.abs(H) == pytest.approx(1 / W, rel=0.02)


@pytest.mark.parametrize("x0", [0.0, 1.0, 3.0, 2.0])
def test_table2d_slope_on_a_grid_point_is_the_cells(x0):
    """Linearized at a grid point (and, for comparison, inside a cell), A = d(cubic.y)/du1 is the
    interpolant's slope there: the node slope of the column at u2 = 0.5 (a grid point too), as
    scipy's spline gives it, not the 0 of a clamp."""
    model = load(str(TEST_MODELS / FILE), "BlocksControlTests.OnGridPoints")
    a = model.linearize(t=0.0, params={"x0": x0}).A[0, 0]
    x1, column = DATA[1:, 0], DATA[1:, 3]
    expected = CubicHermiteSpline(x1, column, _fd_slopes(x1, column))(x0, 1)
    assert a == pytest.approx(float(expected), rel=1e-9, abs=1e-12)
