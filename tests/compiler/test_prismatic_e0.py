"""Regression: a state that is the derivative of another state (x and der(x) both states).

The old Planar.Prismatic named its world axis e0 (tests/compiler/models/PrismaticE0.mph); with
it the dummy-derivative choice of the slider-crank keeps guide.s and der(guide.s) as states.
The generated F then had no row tying the component der(guide.s) of y to y' of guide.s: one
row fewer than unknowns, a structurally singular initial problem (rank 145 of 146), and the
dF/dy column of that component held dF/dy' entries. Codegen now appends y'_x - y_der(x) = 0.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mphlang
from mphlang.compiler.codegen import generate
from mphlang.compiler.flatten import flatten
from mphlang.compiler.structure.analyze import analyze
from mphlang.lang.parser import parse

MODELS = Path(__file__).resolve().parent / "models"

SECOND_ORDER = """
model SecondOrder
  Real x(start = 1, fixed = true);
  Real v(start = 0, fixed = true);
equation
  v = der(x);
  der(der(x)) = -x;
end SecondOrder;
"""


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path / "cache"))


def _second_order():
    return generate(analyze(flatten(parse(SECOND_ORDER, "SecondOrder.mph"), "SecondOrder")))


def _point(system):
    """y, y' by name: x = 0.3, der(x) = -0.7 (as y), v = 0.2 (when v is still an unknown); x' = 0.5, der(x)' = 1.1."""
    y_of = {"x": 0.3, "der(x)": -0.7, "v": 0.2}
    yp_of = {"x": 0.5, "der(x)": 1.1}
    return (np.array([y_of[n] for n in system.names]), np.array([yp_of.get(n, 0.0) for n in system.names]))


def test_derivative_state_gets_its_own_row():
    compiled = _second_order()
    system = compiled.system
    assert [s.name for s in compiled.structured.layout.y] == ["x", "der(x)", "v"]  # both x and der(x) states
    assert list(system.names[:2]) == ["x", "der(x)"]  # v = der(x) may be computed in closed form
    y, yp = _point(system)
    residual = system.residual(0.0, y, yp, system.p, np.zeros(0))
    assert residual.shape == (system.n,)
    # der(der(x)) = -x, the link der(x) [as y'_x] = der(x) [as y], and v = der(x) if v is in y
    expected = [abs(1.1 + 0.3), abs(0.5 + 0.7)] + ([abs(0.2 - 0.5)] if "v" in system.names else [])
    np.testing.assert_allclose(sorted(np.abs(residual)), sorted(expected), rtol=1e-14)


def test_jacobians_of_the_link_equal_finite_differences():
    system = _second_order().system
    (y, yp), p, u = _point(system), system.p, np.zeros(0)
    jy, jyp = (m.toarray() for m in system.jac_matrices(0.0, y, yp, p, u))
    for j in range(system.n):
        e = np.zeros(system.n)
        e[j] = 1e-7
        np.testing.assert_allclose(jy[:, j], (system.residual(0.0, y + e, yp, p, u)
                                              - system.residual(0.0, y - e, yp, p, u)) / 2e-7, atol=1e-7)
        np.testing.assert_allclose(jyp[:, j], (system.residual(0.0, y, yp + e, p, u)
                                               - system.residual(0.0, y, yp - e, p, u)) / 2e-7, atol=1e-7)
    assert np.linalg.matrix_rank(jy + 10.0 * jyp) == system.n  # the BDF Newton matrix is regular


def test_second_order_chain_simulates_a_cosine():
    from mphlang.runtime.simulate import simulate

    system = _second_order().system
    result = simulate(system, 0.0, 3.0, rtol=1e-9, atol=1e-11, points=31)
    assert result.status == "success", result.message
    np.testing.assert_allclose(result["x"], np.cos(result.t), atol=1e-6)
    np.testing.assert_allclose(result["v"], -np.sin(result.t), atol=1e-6)


def test_slider_crank_with_the_e0_prismatic_initialises_and_stays_on_the_loop():
    model = mphlang.load(MODELS / "PrismaticE0.mph", "PrismaticE0.SliderCrank")
    system = model.system
    assert len(system.residual(0.0, system.y0, np.zeros(system.n), system.p, np.zeros(0))) == system.n
    result = model.simulate(stop=0.1, points=11)
    assert result.status == "success", result.message
    theta = np.asarray(result["crankJoint.phi"])
    assert theta[0] == pytest.approx(np.pi / 4, abs=1e-12) and result["crankJoint.w"][0] == pytest.approx(10.0)
    a, b = 0.1, 0.3  # slider position of a slider-crank with the guide through the crank pivot
    slider = a * np.cos(theta) + np.sqrt(b**2 - a**2 * np.sin(theta) ** 2)
    assert np.max(np.abs(result["piston.r[1]"] - slider)) < 1e-6
    assert np.max(np.abs(result["piston.r[2]"])) < 1e-9
