"""Hydraulic library against its stated laws (tests/library/models/HydraulicTests.mph).

The semi-active damper's force-velocity properties are in test_damper.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from library_support import (SKIP_REASON, assert_relation, final, pipeline_available, series, simulate,
                             times)

pytestmark = pytest.mark.skipif(not pipeline_available(), reason=SKIP_REASON)

FILE = "HydraulicTests.mph"


def _reg_root(x: np.ndarray, delta: float) -> np.ndarray:
    """Hydraulic.regRoot: sign(x)*sqrt(|x|), the C1 cubic x*(5 - (x/delta)^2)/(4*sqrt(delta)) inside."""
    turbulent = x / np.sqrt(np.maximum(np.abs(x), delta))
    laminar = x * (5 - (x / delta) ** 2) / (4 * np.sqrt(delta))
    return np.where(np.abs(x) >= delta, turbulent, laminar)


def test_orifice_flow_law_turbulent_and_laminar():
    cd_a, rho, dp_lin = 0.7 * 1e-6, 850.0, 1e4
    r = simulate(FILE, "HydraulicTests.OrificeDrain", stop=0.01)
    t, dp, q = times(r), series(r, "orifice.dp"), series(r, "orifice.q")
    # 1e-5: output interpolation across the C1 corner at dp_lin is a little less accurate.
    assert_relation(q, cd_a * np.sqrt(2 / rho) * _reg_root(dp, dp_lin), rel=1e-5)
    assert (dp > 1e5).any() and ((dp > 0) & (dp < dp_lin)).any()  # both regimes visited
    # Volume: V/beta*dp' = -q, turbulent: sqrt(dp) falls linearly at K/2, K = beta/V*Cd*A*sqrt(2/rho).
    rate = 0.5 * (1e9 / 1e-4) * cd_a * np.sqrt(2 / rho)
    turbulent = dp > dp_lin
    np.testing.assert_allclose(np.sqrt(dp[turbulent]), np.sqrt(9e5) - rate * t[turbulent], rtol=1e-5)


def test_variable_orifice_follows_its_area():
    r = simulate(FILE, "HydraulicTests.VariableOrificeFlow", stop=1)
    t = times(r)
    assert_relation(series(r, "valve.q"), 0.65 * 1e-6 * t * np.sqrt(2 * 1e6 / 870))


def test_volume_pressure_time_constant():
    # tau = R*V/beta = 2e11*5e-4/1.6e9 = 62.5 ms.
    tau = 2e11 * 5e-4 / 1.6e9
    r = simulate(FILE, "HydraulicTests.VolumeTau", stop=0.4)
    t, p = times(r), series(r, "chamber.p")
    np.testing.assert_allclose(p, 5e6 - 4.9e6 * np.exp(-t / tau), rtol=1e-6)
    assert_relation(series(r, "pressureSensor.p"), p)
    assert_relation(series(r, "flowSensor.q"), (5e6 - p) / 2e11)
    assert_relation(series(r, "restriction.q"), series(r, "flowSensor.q"))


def test_inertance_line_rise():
    # I*q' = dp - R*q: q = dp/R*(1 - exp(-t*R/I)) = 2e-4*(1 - exp(-10 t)).
    r = simulate(FILE, "HydraulicTests.InertanceLine", stop=0.5)
    t = times(r)
    np.testing.assert_allclose(series(r, "line.q"), 2e-4 * (1 - np.exp(-10 * t)), rtol=0, atol=1e-9)


def test_accumulator_polytropic_law():
    r = simulate(FILE, "HydraulicTests.AccumulatorCharge", stop=50)
    t = times(r)
    v_gas = 1e-3 - 1e-5 * t
    assert_relation(series(r, "accumulator.V_liquid"), 1e-5 * t)
    np.testing.assert_allclose(series(r, "accumulator.p"), 1e6 * (1e-3 / v_gas) ** 1.4, rtol=1e-6)
    invariant = series(r, "accumulator.p") * series(r, "accumulator.V_gas") ** 1.4
    assert_relation(invariant, 1e6 * 1e-3**1.4)
    assert final(r, "accumulator.p") == pytest.approx(1e6 * 2**1.4, rel=1e-5)


def test_check_valve_flows_one_way():
    r = simulate(FILE, "HydraulicTests.CheckValveOneWay", stop=2)
    dp, q = series(r, "valve.dp"), series(r, "valve.q")
    leak, crack = 1e-14, 2e5
    closed = dp <= crack
    assert closed.any() and (dp < 0).any()  # the chamber is sucked below the tank pressure too
    # Leakage only (to 1e-6 of the open valve's flow, a thousandth of the leakage itself).
    assert_relation(q[closed], leak * dp[closed], scale=np.abs(q).max())
    assert q.min() >= leak * dp.min() - 1e-6 * np.abs(q).max()  # never a backward flow beyond leakage
    assert q.max() > 1e-6  # it opened
    open_ = ~closed
    opening = np.minimum(1, (dp[open_] - crack) / 1e5)
    law = leak * dp[open_] + 0.7 * 1e-6 * opening * np.sqrt(2 / 850) * _reg_root(dp[open_] - crack, 1e3)
    assert_relation(q[open_], law)


def test_cylinder_force_balance_and_continuity():
    # At steady motion p*A balances the 5 kN load (p = 50 bar) and the piston speed carries the
    # orifice flow: v = Cd*A_o*sqrt(2*(p_s - p)/rho)/A.
    r = simulate(FILE, "HydraulicTests.CylinderForce", stop=1, rtol=1e-8)
    p = series(r, "cylinder.p")
    assert_relation(series(r, "cylinder.f"), p * 1e-3)
    assert final(r, "cylinder.p") == pytest.approx(5e6, rel=1e-5)
    v_expected = 0.7 * 1e-6 * np.sqrt(2 * (1e7 - 5e6) / 850) / 1e-3
    assert final(r, "load.v") == pytest.approx(v_expected, rel=1e-5)
    assert_relation(series(r, "cylinder.V"), 1e-4 + 1e-3 * series(r, "cylinder.s"))


def test_constant_flow_fills_a_closed_volume():
    r = simulate(FILE, "HydraulicTests.ConstantFlowFill", stop=1)
    assert_relation(series(r, "chamber.p"), 1e5 + 1e6 * times(r))
