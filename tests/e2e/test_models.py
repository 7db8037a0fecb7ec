"""Every example model in models/ runs as `mph simulate FILE` runs it, with a physical check.

CHECKS maps each model file (relative to models/) to a function of its result; the
registry test fails when a model has no check (or a check has no model). The expected
values are closed forms, conserved quantities or an independent scipy computation, each
with its tolerance stated; the models' own comments say what they show.

The runs go through the Python API in this process, once per session (`example_result`
of tests/conftest.py, shared with the library tests), with the settings of the model's
experiment annotation, which are those of `mph simulate FILE`: the last test checks that
the command writes exactly that result. HORIZONS shortens a few runs, each saying why the
check keeps its strength.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from library_support import circle_intersection, example_result

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
G = 9.81


def _pipeline_available() -> bool:
    """True once the compiler pipeline exposes `mphlang.load` (SPEC §4)."""
    try:
        import mphlang
    except ImportError:
        return False
    return callable(getattr(mphlang, "load", None))


needs_pipeline = pytest.mark.skipif(not _pipeline_available(),
                                    reason="the compiler pipeline (mphlang.load) has not landed on this branch yet")

PIPELINE_BUGS: dict[str, str] = {
    "vehicle/HydraulicCar.mph": "0.8 s take 400 s: the 16 check valves' events and kHz pressure modes "
                                "(models/vehicle/README, issue 16, open); too slow for the suite",
}
"""Models held back by a known pipeline bug (they run with MPH_LIBRARY_TESTS=1): the reason."""

HORIZONS: dict[str, float] = {
    # The double scroll is reached at once (the first change of scroll is at 0.3 s) and the
    # state changes scroll every 2-5 s: from 10 to 30 s it does so about 7 times, which the
    # check counts; the annotation's 100 s (50 000 steps) would repeat that 35 times.
    "electrical/ChuaCircuit.mph": 30.0,
    # One degree of freedom, no friction: the motion repeats with each crank revolution
    # (0.87 s), so 1 s passes through every configuration of both loops; the closures are
    # checked pointwise. Shared with tests/library/test_planar.py.
    "mechanical/DoubleFourBar.mph": 1.0,
    # The cars' 12 s rig runs are the study's (models/vehicle/README.md); 0.8 s see the road
    # fade in under all four wheels and the controller at work, which is what the checks (and
    # tests/vehicle, sharing the run) look at. (Longer runs end near the first tyre lift-off.)
    "vehicle/SemiActiveCar.mph": 0.8,
    "vehicle/HydraulicCar.mph": 0.8,
    # The first rocker extreme (where the preferred rocker angle must be given up) is at 0.2 s;
    # 1.2 s covers a full crank turn after it.
    "mechanical/FourBarRockerStates.mph": 1.2,
}
"""Stop times shorter than the experiment annotation's, where the check loses nothing."""


SLOW = {"vehicle/SemiActiveCar.mph"}
"""Models whose compile alone is over 20 s (the car: 1309 equations, 38 s; shared with tests/vehicle)."""


def _model_params() -> list:
    """Every model of CHECKS, those of PIPELINE_BUGS skipped unless MPH_LIBRARY_TESTS=1, SLOW marked slow."""
    gated = os.environ.get("MPH_LIBRARY_TESTS") != "1"
    return [pytest.param(name, marks=[pytest.mark.skipif(gated and name in PIPELINE_BUGS,
                                                         reason=PIPELINE_BUGS.get(name, ""))]
                         + ([pytest.mark.slow] if name in SLOW else []))
            for name in sorted(CHECKS)]


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a result CSV by name; the first column (time) is also available as 'time'."""
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    data = {name.strip(): values[:, j] for j, name in enumerate(header)}
    data["time"] = values[:, 0]
    return data


def _crossing_times(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Times where x crosses zero downwards, linearly interpolated."""
    i = np.where((x[:-1] > 0) & (x[1:] <= 0))[0]
    return t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])


def _second_order_step(t: np.ndarray, w0: float, zeta: float) -> np.ndarray:
    """Unit step response of w0^2/(s^2 + 2*zeta*w0*s + w0^2), zeta < 1."""
    wd = w0 * np.sqrt(1 - zeta**2)
    return 1 - np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))




# ------------------------------------------------------------------ electrical
def check_rlc(r):
    # w0 = 1000 rad/s, zeta = 0.5: the capacitor voltage is the second-order step response.
    np.testing.assert_allclose(r["c.v"], _second_order_step(r["time"], 1000.0, 0.5), atol=1e-3)
    assert r["c.v"].max() == pytest.approx(1 + np.exp(-0.5 * np.pi / np.sqrt(0.75)), rel=1e-3)


def check_capacitor_loop(r):
    # Index 2: i_source = -(C1 + C2)*dv/dt - v/R for v = sin(2*pi*50*t); the currents split 1 : 3.
    t, w = r["time"], 2 * np.pi * 50
    expected = -(4e-6 * w * np.cos(w * t) + np.sin(w * t) / 1e3)
    np.testing.assert_allclose(r["source.i"], expected, atol=1e-3 * np.abs(expected).max())
    np.testing.assert_allclose(r["c2.i"], 3 * r["c1.i"], atol=1e-6 * np.abs(r["c2.i"]).max())


def check_inductor_cutset(r):
    # Index 2: v_source = -(L1 + L2)*di/dt for i = 0.1*sin(2*pi*50*t); the voltages split 1 : 3.
    t, w = r["time"], 2 * np.pi * 50
    expected = -0.4 * 0.1 * w * np.cos(w * t)
    np.testing.assert_allclose(r["source.v"], expected, atol=1e-3 * np.abs(expected).max())
    np.testing.assert_allclose(r["l2.v"], 3 * r["l1.v"], atol=1e-6 * np.abs(r["l2.v"]).max())


def check_diode_rectifier(r):
    # The load never sees a negative voltage; in the last period it sits one diode drop
    # (about 1 V at these currents) below the 10 V peak, rippling by about V*T/(R*C) = 0.4 V.
    last = r["time"] >= 0.18
    assert r["load.v"].min() > -1e-6
    assert 8.0 < r["load.v"][last].min() and r["load.v"][last].max() < 10.0
    assert r["load.v"][last].max() - r["load.v"][last].min() < 0.6


def check_chua(r):
    # Chaos on the double scroll: late in the run the state visits both scrolls (beyond the
    # breakpoints +-1 V, around the equilibria +-1.5 V), again and again, and stays bounded.
    late = r["time"] > 10
    v = r["C1.v"][late]
    assert v.min() < -1.5 and v.max() > 1.5
    outer = np.sign(v[np.abs(v) > 1.5])
    assert np.count_nonzero(np.diff(outer)) >= 4  # changes of scroll
    assert np.abs(r["C1.v"]).max() < 6


# ------------------------------------------------------------------ mechanical
def check_damped_oscillator(r):
    # w0 = 10 rad/s, zeta = 0.1, released from 0.1 m at rest.
    t, zeta, w0 = r["time"], 0.1, 10.0
    wd = w0 * np.sqrt(1 - zeta**2)
    expected = 0.1 * np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    np.testing.assert_allclose(r["mass.s"], expected, atol=1e-5)


def check_mass_chain(r):
    # At rest every link carries F = 10 N, so the end mass sits at N*F/c = 0.1 m.
    assert r["mass[10].s"][-1] == pytest.approx(0.1, rel=1e-3)
    assert r["link[1].f"][-1] == pytest.approx(10.0, rel=1e-2)


def check_cartesian_pendulum(r):
    # The constraint holds and the large-amplitude period is 4*sqrt(L/g)*K(sin(30 deg)^2).
    np.testing.assert_allclose(r["x"] ** 2 + r["y"] ** 2, 1.0, atol=1e-5)
    periods = np.diff(_crossing_times(r["time"], r["x"]))
    np.testing.assert_allclose(periods, 4 * np.sqrt(1 / G) * ellipk(0.25), rtol=1e-4)


def check_planar_pendulum(r):
    # Physical pendulum, L_eq = (I + m*L^2)/(m*L) = 1.01 m, released at 60 degrees.
    periods = np.diff(_crossing_times(r["time"], r["bob.frame_a.x"]))
    np.testing.assert_allclose(periods, 4 * np.sqrt(1.01 / G) * ellipk(0.25), rtol=1e-4)
    np.testing.assert_allclose(np.hypot(r["bob.frame_a.x"], r["bob.frame_a.y"]), 1.0, atol=1e-5)


def _check_first_loop(r):
    theta = r["jointA.phi"]
    c_x, c_y = circle_intersection((0.2 * np.cos(theta), 0.2 * np.sin(theta)), 0.5, (0.55, 0.0), 0.45)
    np.testing.assert_allclose(r["rocker.frame_a.x"], c_x, atol=1e-6)
    np.testing.assert_allclose(r["rocker.frame_a.y"], c_y, atol=1e-6)
    return c_x, c_y


def check_four_bar(r):
    # The coupler-rocker joint C stays on the closed-form solution of the loop equations.
    _check_first_loop(r)
    assert r["jointA.phi"][-1] - r["jointA.phi"][0] > 2 * np.pi


def check_four_bar_rocker_states(r):
    # The same linkage with the rocker angle preferred: the loop stays closed through the
    # switch away from it at the rocker's extreme position.
    check_four_bar(r)
    assert r.stats["state_switches"] >= 1


def check_double_four_bar(r):
    # Both loops closed: C from the crank angle, then F from E on the extended rocker.
    c_x, c_y = _check_first_loop(r)
    rocker_dir = np.arctan2(-c_y, 0.55 - c_x)
    e_x, e_y = 0.55 + 0.2 * np.cos(rocker_dir), 0.2 * np.sin(rocker_dir)
    f_x, f_y = circle_intersection((e_x, e_y), 0.3, (1.0, -0.3), 0.3)
    np.testing.assert_allclose(r["rocker2.frame_a.x"], f_x, atol=1e-6)
    np.testing.assert_allclose(r["rocker2.frame_a.y"], f_y, atol=1e-6)


def check_slider_crank(r):
    # x = a*cos(theta) + sqrt(b^2 - a^2*sin(theta)^2), a = 0.1 m, b = 0.3 m.
    # To 1e-6 m as the four-bar: the crank angle is algebraic here (the states are the
    # slider's), reported from the output interpolation (1.8e-7 off at one of 2001 rows).
    theta = r["crankJoint.phi"]
    np.testing.assert_allclose(r["guide.s"], 0.1 * np.cos(theta) + np.sqrt(0.09 - 0.01 * np.sin(theta) ** 2),
                               atol=1e-6)


# ------------------------------------------------------------------ electromechanical
def check_dc_motor(r):
    # The PI integral action restores the 100 rad/s reference under the load; at rest the
    # motor torque k*i balances friction and load: i = (1e-4*100 + 0.05)/0.1 = 0.6 A.
    assert r["rotor.w"][-1] == pytest.approx(100.0, rel=1e-3)
    assert r["armatureInductance.i"][-1] == pytest.approx(0.6, rel=1e-3)


def check_loudspeaker(r):
    # Energy: delivered by the source = dissipated + stored, to the solver tolerance.
    assert r["E_source"][-1] > 0
    assert np.abs(r["E_error"]).max() < 1e-3 * np.abs(r["E_source"]).max()
    assert r["membrane.s"].max() <= 1e-12  # the electrostatic force only attracts


# ------------------------------------------------------------------ hydraulic
def check_fill_volume(r):
    # tau = R*V/beta = 10 ms: p = 10 bar - 9 bar*exp(-t/tau).
    np.testing.assert_allclose(r["chamber.p"], 10e5 - 9e5 * np.exp(-r["time"] / 0.01), rtol=1e-4)


def check_cylinder_mass(r):
    # At rest p = p_supply and p*A = c*x: x = 1e7*1e-3/1e6 = 10 mm.
    assert r["load.s"][-1] == pytest.approx(0.01, rel=1e-3)
    assert r["cylinder.p"][-1] == pytest.approx(1e7, rel=1e-3)


def check_semi_active_damper(r):
    # Default I = 1 A, 1 m/s strokes: a few kN, rebound stronger than compression, no force at rest.
    last = r["time"] >= 2 / 3
    force, velocity = r["f_damping"][last], r["v"][last]
    assert 1e3 < force.max() < 4e3 and 0.5e3 < -force.min() < 2e3
    assert force.max() > 1.2 * -force.min()
    moving = np.abs(velocity) > 0.1
    assert np.all(np.sign(force[moving]) == np.sign(velocity[moving]))


# ------------------------------------------------------------------ control, vehicle, events
def check_pi_loop(r):
    # Pole-zero cancellation: y = 1 - exp(-2 t) exactly.
    np.testing.assert_allclose(r["plant.y"], 1 - np.exp(-2 * r["time"]), atol=1e-5)


def check_tf_ss(r):
    # Both realisations of 1/(s^2 + 0.4 s + 1) give the step response from t = 1 s.
    t = r["time"]
    expected = np.where(t < 1, 0.0, _second_order_step(np.clip(t - 1, 0, None), 1.0, 0.2))
    np.testing.assert_allclose(r["tf.y"], expected, atol=1e-4)
    np.testing.assert_allclose(r["ss.y[1]"], r["tf.y"], atol=1e-5)


def _quarter_car_reference(t_end: float):
    """Independent scipy integration of the quarter-car from its static equilibrium."""
    ms, mu, ks, cs, kt = 250.0, 35.0, 16000.0, 1000.0, 160000.0

    def rhs(t, x):
        zu, vu, zb, vb = x
        road = np.interp(t, [0, 1, 1.1, 1.2, 10], [0, 0, 0.05, 0, 0])
        fs = ks * (zb - zu) + cs * (vb - vu)
        return [vu, (kt * (road - zu) + fs - mu * G) / mu, vb, (-fs - ms * G) / ms]

    zb0 = -(ms * G / ks + (ms + mu) * G / kt)
    return solve_ivp(rhs, (0, t_end), [-(ms + mu) * G / kt, 0, zb0, 0], max_step=1e-3, rtol=1e-9, atol=1e-12), zb0


def check_quarter_car(r):
    # Static deflection before the bump: suspension m_s*g/k_s, body m_s*g/k_s + (m_s + m_u)*g/k_t.
    before = r["time"] < 0.99
    np.testing.assert_allclose(r["suspension.s_rel"][before], -250 * G / 16000, rtol=1e-5)
    reference, zb0 = _quarter_car_reference(5.0)
    np.testing.assert_allclose(r["body.s"][before], zb0, rtol=1e-5)
    assert r["body.s"].max() - zb0 == pytest.approx(reference.y[2].max() - zb0, rel=1e-3)


def _car_checks(r):
    # At rest at the design position (static equilibrium), wheel loads >= 0 (tyres lift off,
    # never pull), currents inside the valve driver's range.
    for i in range(1, 5):
        assert abs(r[f"body.a[{i}]"][0]) < 1e-6
        assert r[f"tyre[{i}].F"].min() >= 0
        assert np.all((r[f"damper[{i}].current"] >= 0.3 - 1e-9) & (r[f"damper[{i}].current"] <= 1.6 + 1e-9))
    assert np.max(np.abs(r["body.a[1]"])) > 0.05, "the road excites the body"


def check_semi_active_car(r):
    _car_checks(r)


def check_hydraulic_car(r):
    _car_checks(r)
    # The chambers stay above the gas precharge less the intake valve's cracking (no cavitation).
    for i in range(1, 5):
        assert r[f"damper[{i}].compressionChamber.p"].min() > 2e5


def check_damper_rig(r):
    # Default 1 A, 1 m/s strokes: a few kN each way, dissipative (force along the velocity).
    last = r["time"] >= 2 / 3
    force, velocity = r["f_damping"][last], r["v"][last]
    assert 2e3 < force.max() < 6e3 and 1e3 < -force.min() < 5e3
    moving = np.abs(velocity) > 0.1
    assert np.all(np.sign(force[moving]) == np.sign(velocity[moving]))


def check_double_wishbone(r):
    # At rest at the design height until the bump (static load = the ride model's corner),
    # then the wheel rides over the 3 cm bump and the body settles back.
    before = r["time"] < 0.5
    np.testing.assert_allclose(r["rideHeight"][before], 0, atol=1e-7)
    np.testing.assert_allclose(r["tyre.tyre.F"][before], (426.5 + 50) * G, rtol=1e-6)
    assert 0.01 < r["wheelTravel"].max() < 0.06
    assert abs(r["rideHeight"][-1]) < 2e-3


def check_bouncing_ball(r):
    # Apex after bounce k: e^(2k)*h0; the ball never sinks below the floor.
    t, h = r["time"], r["h"]
    t0, e = np.sqrt(2 / G), 0.8
    assert h.min() > -1e-6
    for k in (1, 2, 3):
        start = t0 * (1 + 2 * e * (1 - e ** (k - 1)) / (1 - e))
        end = start + 2 * e**k * t0
        inside = (t > start) & (t < end)
        assert h[inside].max() == pytest.approx(e ** (2 * k), rel=1e-3)


def check_sampled_pi(r):
    # Zero-order hold: u changes only at the sample instants k*T (T = 0.1), and the plant
    # follows x(t_k + T) = u_k + (x_k - u_k)*exp(-T/tau) with tau = 0.5 exactly between them.
    t, u, x = r["time"], r["u"], r["x"]
    jumps = t[1:][np.abs(np.diff(u)) > 0]
    assert np.allclose(jumps, np.round(jumps / 0.1) * 0.1, atol=1e-9)
    k = np.flatnonzero(np.isclose(t, 1.0))[0]
    later = np.flatnonzero(np.isclose(t, 1.1))[0]
    u_held = u[k + 1]
    assert x[later] == pytest.approx(u_held + (x[k] - u_held) * np.exp(-0.1 / 0.5), abs=1e-6)


CHECKS = {
    "events/SampledPI.mph": check_sampled_pi,
    "electrical/RLC.mph": check_rlc,
    "electrical/CapacitorLoop.mph": check_capacitor_loop,
    "electrical/InductorCutset.mph": check_inductor_cutset,
    "electrical/DiodeRectifier.mph": check_diode_rectifier,
    "electrical/ChuaCircuit.mph": check_chua,
    "mechanical/DampedOscillator.mph": check_damped_oscillator,
    "mechanical/MassChain.mph": check_mass_chain,
    "mechanical/CartesianPendulum.mph": check_cartesian_pendulum,
    "mechanical/PlanarPendulum.mph": check_planar_pendulum,
    "mechanical/FourBar.mph": check_four_bar,
    "mechanical/FourBarRockerStates.mph": check_four_bar_rocker_states,
    "mechanical/DoubleFourBar.mph": check_double_four_bar,
    "mechanical/SliderCrank.mph": check_slider_crank,
    "electromechanical/DCMotorPI.mph": check_dc_motor,
    "electromechanical/Loudspeaker.mph": check_loudspeaker,
    "hydraulic/FillVolume.mph": check_fill_volume,
    "hydraulic/CylinderMass.mph": check_cylinder_mass,
    "hydraulic/SemiActiveDamper.mph": check_semi_active_damper,
    "control/PILoop.mph": check_pi_loop,
    "control/TransferFunctionStateSpace.mph": check_tf_ss,
    "vehicle/QuarterCar.mph": check_quarter_car,
    "vehicle/SemiActiveCar.mph": check_semi_active_car,
    "vehicle/HydraulicCar.mph": check_hydraulic_car,
    "vehicle/DamperRig.mph": check_damper_rig,
    "vehicle/DoubleWishbone.mph": check_double_wishbone,
    "events/BouncingBall.mph": check_bouncing_ball,
}
"""Model file (relative to models/) -> physical check of its `mph simulate` result."""


LIBRARY_FILES = {"vehicle/Car.mph"}
"""Files of models/ that hold a package used by the models beside them, not a model to simulate."""


def test_every_model_has_a_check():
    files = {path.relative_to(MODELS).as_posix() for path in MODELS.rglob("*.mph")} - LIBRARY_FILES
    assert not files - set(CHECKS), f"models without a check in CHECKS: {sorted(files - set(CHECKS))}"
    assert not set(CHECKS) - files, f"checks without a model: {sorted(set(CHECKS) - files)}"
    assert set(HORIZONS) <= set(CHECKS), f"horizons without a model: {sorted(set(HORIZONS) - set(CHECKS))}"


def _result(relative: str):
    """The session's run of models/<relative> (HORIZONS applied); a failed run fails the test."""
    result = example_result(relative, stop=HORIZONS.get(relative))
    assert result.status != "failed", f"{relative}: {result.message}"
    return result


@needs_pipeline
@pytest.mark.parametrize("relative", _model_params())
def test_model_simulates_with_physics(relative):
    CHECKS[relative](_result(relative))


@needs_pipeline
def test_mph_simulate_writes_the_result_the_checks_read(mph, tmp_path):
    """`mph simulate FILE -o out.csv` (the same entry point, in-process) gives the API's run, digit for digit."""
    relative = "electrical/RLC.mph"
    done = mph("simulate", MODELS / relative, "-o", "out.csv")
    assert done.returncode == 0, done.stderr
    written, result = _read_csv(tmp_path / "out.csv"), _result(relative)
    assert set(written) == {"time", *result.trajectory_names, *result.param_names}
    for name, column in written.items():
        np.testing.assert_array_equal(column, result[name], err_msg=name)
