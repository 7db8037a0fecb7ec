"""Switching library components: the diode rectifier against an independent solve, an ElastoGap stop."""

import math

import numpy as np
import pytest
from event_support import SOLVERS, event_times, example, fixture
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

# DiodeRectifier.mph: 10 V 50 Hz source, Diode(Ids = 1e-9, Vt = 0.025, Maxexp = 15, R = 1e8),
# C = 470 uF smoothing capacitor parallel to a 1 kOhm load
IDS, VT, MAXEXP, R_PARALLEL, C, R_LOAD = 1e-9, 0.025, 15.0, 1e8, 470e-6, 1e3


def _diode_current(v: float) -> float:
    x = v / VT
    if x > MAXEXP:  # the library's linear continuation of the Shockley law
        return IDS * (math.exp(MAXEXP) * (1 + x - MAXEXP) - 1) + v / R_PARALLEL
    return IDS * (math.exp(x) - 1) + v / R_PARALLEL


def _rectifier_rhs(t, y):
    v_diode = 10 * math.sin(2 * math.pi * 50 * t) - y[0]
    return [(_diode_current(v_diode) - y[0] / R_LOAD) / C]


@pytest.fixture(scope="module")
def rectifier_reference():
    # hand-written reference: explicit DOP853 with a step of at most 1/400 of a period
    # (the conductance is capped by the linear continuation, so the problem is not stiff)
    return solve_ivp(_rectifier_rhs, (0, 0.2), [0.0], method="DOP853", rtol=1e-11, atol=1e-12,
                     max_step=5e-5, dense_output=True)


@pytest.mark.parametrize("solver", SOLVERS)
def test_diode_rectifier_matches_an_independent_solve(solver, rectifier_reference):
    result = example("electrical/DiodeRectifier.mph").simulate(solver=solver, rtol=1e-8)
    assert result.status == "success", result.message
    t, v = np.asarray(result.t), np.asarray(result["c.v"])
    np.testing.assert_allclose(v, rectifier_reference.sol(t)[0], atol=2e-5)
    # the diode's law switches branches twice per period, each a located state event
    assert result.stats["state_events"] == 20
    assert all("Diode.mph:10:3" in d for _, d in result.events)
    # ... at the instants where the reference's diode voltage crosses Maxexp*Vt
    np.testing.assert_allclose(event_times(result), _branch_switches(rectifier_reference), atol=1e-6)


def _branch_switches(reference) -> np.ndarray:
    """Times at which v_diode/Vt of the reference crosses Maxexp (bracketed on a fine grid, then Brent)."""
    def excess(t):
        return (10 * np.sin(2 * np.pi * 50 * t) - reference.sol(t)[0]) / VT - MAXEXP

    grid = np.linspace(0, 0.2, 40001)
    values = excess(grid)
    brackets = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))
    return np.array([brentq(excess, grid[k], grid[k + 1], xtol=1e-14) for k in brackets])


@pytest.mark.parametrize("solver", SOLVERS)
def test_mass_hitting_an_elastogap_stop(solver):
    result = fixture("GapStop.mph").simulate(solver=solver)
    assert result.status == "success", result.message
    m, c, d, v0 = 1.0, 1e4, 2.0, 1.0
    omega = math.sqrt(c / m - (d / (2 * m)) ** 2)
    contact = event_times(result, "")
    assert len(contact) >= 2
    t_in, t_out = contact[0], contact[1]
    assert t_in == pytest.approx(0.5, rel=1e-8)  # free flight over 0.5 m at 1 m/s
    # light damping: the contact lasts about half a period of the spring-mass system
    assert t_out - t_in == pytest.approx(math.pi / omega, rel=2e-2)
    t, s, v = np.asarray(result.t), np.asarray(result["mass.s"]), np.asarray(result["mass.v"])
    # peak penetration ~ v0/omega_n, reduced slightly by the damping
    penetration = np.max(s) - 0.5
    assert 0.9 * v0 / math.sqrt(c / m) < penetration < v0 / math.sqrt(c / m)
    # rebound: energy lost in the damper, restitution about exp(-zeta*pi/sqrt(1-zeta^2))
    zeta = d / (2 * math.sqrt(c * m))
    after = v[t > t_out + 1e-3][0]
    assert -after == pytest.approx(v0 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=2e-2)
    assert after < 0 and np.all(v[t > t_out + 1e-3] == pytest.approx(after, rel=1e-6))
