"""Physics checks of the demonstrator car (models/vehicle/), on short runs shared with tests/e2e.

- static equilibrium: at the design position nothing accelerates and the wheel loads carry the
  weight, with no pitch or roll moment;
- ride modes: the linearized undamped chassis against an independent mass-stiffness model
  (numpy: seven degrees of freedom, heave, pitch, roll and four wheels), and the bands of the
  issue (body heave 1 ... 1.5 Hz, wheel hop 10 ... 15 Hz);
- energy: kinetic + potential energy gained = road work - tyre losses - damper work, pointwise;
  the damper energy is the integral of the damper power;
- road: the model's wheel inputs equal road.py's evaluation (an independent numpy sum), the
  rear wheels follow the front ones wheelbase/speed later, left and right differ, 4.2 cm peak;
- controller: with all gains 0 every valve runs at 0.3 A + I_bias.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from library_support import MODELS, SKIP_REASON, example_result, pipeline_available, series, times

pytestmark = [pytest.mark.skipif(not pipeline_available(), reason=SKIP_REASON),
              pytest.mark.slow]  # they share the car's compile, 38 s

VEHICLE = MODELS / "vehicle"
TEST_MODELS = Path(__file__).resolve().parent / "models" / "VehicleTests.mph"
SHORT = 0.8
"""Simulated seconds of the shared runs: the road fades in over the first second and the rear wheels
follow 0.14 s late. (Runs of the standard car end with a Newton failure near the first tyre lift-off,
about 0.9 s: an open problem, see models/vehicle/README.md.)"""
G = 9.81


def _car():
    """The 2 s run of the semi-active car with the standard controller (shared with tests/e2e)."""
    return example_result("vehicle/SemiActiveCar.mph", stop=SHORT)


@functools.lru_cache(maxsize=None)
def _road_module():
    sys.path.insert(0, str(VEHICLE))
    try:
        import road
    finally:
        sys.path.remove(str(VEHICLE))
    return road


@functools.lru_cache(maxsize=None)
def _passive_linearization():
    import mphlang

    model = mphlang.load(str(TEST_MODELS), "VehicleTests.PassiveChassis", libs=[str(VEHICLE)])
    return model.linearize(t=0.0)


def _value(result, name: str) -> float:
    return float(np.asarray(result[name])[0]) if np.ndim(result[name]) else float(result[name])


def test_static_equilibrium_at_the_design_position():
    result = _car()
    first = {name: series(result, name)[0] for name in
             ["body.a_z", "body.a_theta", "body.a_phi", *(f"wheel[{i}].a" for i in range(1, 5))]}
    for name, value in first.items():
        assert abs(value) < 1e-6, f"{name} = {value} at t = 0"
    loads = np.array([series(result, f"tyre[{i}].F")[0] for i in range(1, 5)])
    weight = _value(result, "m_total") * G
    assert loads.sum() == pytest.approx(weight, rel=1e-9)
    a, b = _value(result, "a"), _value(result, "b")
    front, rear = loads[:2].sum(), loads[2:].sum()
    assert front / weight == pytest.approx(_value(result, "frontShare"), rel=1e-9)
    # The sprung loads balance about the sprung centre of mass.
    m_front = 2 * _value(result, "m_unsprungFront")
    m_rear = 2 * _value(result, "m_unsprungRear")
    assert (front - m_front * G) * a == pytest.approx((rear - m_rear * G) * b, rel=1e-9)


def _mass_stiffness(lin_params: dict) -> tuple[np.ndarray, np.ndarray]:
    """M and K of the undamped chassis in q = (z, theta, phi, s1 ... s4), from the energies."""
    p = lin_params
    x = np.array([p["a"], p["a"], -p["b"], -p["b"]])
    y = np.array([p["trackFront"], -p["trackFront"], p["trackRear"], -p["trackRear"]]) / 2
    corner = np.zeros((4, 7))  # suspension deflection body corner - wheel, per unit q
    corner[:, 0], corner[:, 1], corner[:, 2] = 1, -x, y
    corner[:, 3:] = -np.eye(4)
    k = np.array([p["k_front"], p["k_front"], p["k_rear"], p["k_rear"]])
    K = corner.T @ np.diag(k) @ corner
    for left, right, k_bar in ((0, 1, p["k_barFront"]), (2, 3, p["k_barRear"])):
        difference = corner[left] - corner[right]
        K += k_bar * np.outer(difference, difference)
    K[3:, 3:] += p["k_tyre"] * np.eye(4)
    m_u = [p["m_unsprungFront"]] * 2 + [p["m_unsprungRear"]] * 2
    M = np.diag([p["m_body"], p["Iyy"], p["Ixx"], *m_u])
    return M, K


CHASSIS_PARAMETERS = ("a", "b", "trackFront", "trackRear", "k_front", "k_rear", "k_barFront", "k_barRear",
                      "k_tyre", "m_unsprungFront", "m_unsprungRear", "m_body", "Iyy", "Ixx")


def _ride_frequencies() -> np.ndarray:
    """Undamped ride frequencies (Hz, ascending) of the car's parameters, by the numpy model."""
    result = _car()
    M, K = _mass_stiffness({name: _value(result, name) for name in CHASSIS_PARAMETERS})
    return np.sort(np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True))) / (2 * np.pi)


def test_ride_modes_are_in_the_bands_of_a_saloon():
    frequencies = _ride_frequencies()
    body, wheels = frequencies[:3], frequencies[3:]
    assert 1.0 <= body[0] <= 1.5 and 1.0 <= body[1] <= 1.5, f"heave and pitch {body[:2]} Hz"
    assert np.all((wheels >= 10) & (wheels <= 15)), f"wheel hop {wheels} Hz"


def test_linearized_chassis_has_the_ride_modes_of_the_mass_stiffness_model():
    eigen = _passive_linearization().eigenvalues
    assert np.max(np.abs(eigen.real)) < 1e-6 * np.max(np.abs(eigen))
    frequencies = np.sort(eigen.imag[eigen.imag > 1e-3]) / (2 * np.pi)
    np.testing.assert_allclose(frequencies, _ride_frequencies(), rtol=1e-6)


def test_energy_balance_of_the_car():
    result = _car()
    t = times(result)
    stored = series(result, "E_kinetic") + series(result, "E_potential")
    losses = sum(series(result, f"tyre[{i}].E_loss") for i in range(1, 5)) + series(result, "E_dampers")
    balance = (stored - stored[0]) - (series(result, "W_road") - losses)
    scale = np.max(np.abs(series(result, "W_road"))) + np.max(np.abs(losses))
    assert scale > 1.0, "the road did work on the car"
    assert np.max(np.abs(balance)) < 2e-3 * scale
    power = sum(series(result, f"damper[{i}].P") for i in range(1, 5))
    assert np.all(power >= -1e-6 * np.max(np.abs(power))), "a semi-active damper only dissipates"
    integral = np.concatenate([[0.0], np.cumsum(np.diff(t) * (power[1:] + power[:-1]) / 2)])
    np.testing.assert_allclose(series(result, "E_dampers"), integral, atol=2e-3 * integral[-1])


def test_road_inputs_are_the_documented_random_road():
    result, road = _car(), _road_module()
    t = times(result)
    sample = road.scaled(road.draw())
    expected = road.wheel_heights(sample, t)
    for i in range(4):
        np.testing.assert_allclose(series(result, f"road.z[{i + 1}]"), expected[i], atol=1e-9)
    delay = _value(result, "wheelbase") / _value(result, "speed")
    later = t >= delay
    for front, rear in ((1, 3), (2, 4)):
        shifted = np.interp(t[later] - delay, t, series(result, f"road.z[{front}]"))
        np.testing.assert_allclose(series(result, f"road.z[{rear}]")[later], shifted, atol=2e-4)
    assert np.max(np.abs(expected[0] - expected[1])) > 5e-3, "left and right tracks differ"
    full = road.wheel_heights(sample, np.linspace(0, road.DURATION, 24001))
    assert np.max(np.abs(full)) == pytest.approx(road.PEAK, rel=1e-3)


def test_road_sample_in_car_mph_is_what_the_seed_gives():
    road = _road_module()
    assert road.main(["--check"]) == 0


def test_uncontrolled_car_runs_at_constant_current():
    bias = 0.4
    params = {f"controller.{name}": 0.0 for name in ("c_heave", "c_pitch", "c_roll", "k_pitch")}
    params["controller.I_bias"] = bias
    result = example_result("vehicle/SemiActiveCar.mph", stop=0.5, params=params)
    for i in range(1, 5):
        np.testing.assert_allclose(series(result, f"damper[{i}].current"), 0.3 + bias, atol=1e-9)


def _quarter_car_eigenvalues(m_body, m_wheel, k_wheel, c_wheel, k_tyre, d_tyre) -> np.ndarray:
    """Eigenvalues of the linear quarter car (body on spring and damper, wheel on the tyre)."""
    M = np.diag([m_body, m_wheel])
    K = np.array([[k_wheel, -k_wheel], [-k_wheel, k_wheel + k_tyre]])
    D = np.array([[c_wheel, -c_wheel], [-c_wheel, c_wheel + d_tyre]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    return np.linalg.eigvals(A)


def test_double_wishbone_corner_matches_the_ride_models_front_corner():
    """Same static load (tests/e2e checks it from the run), body and wheel-hop modes within 3 %."""
    import mphlang

    model = mphlang.load(str(VEHICLE / "DoubleWishbone.mph"))
    eigen = model.linearize(t=0.0).eigenvalues
    linkage = np.sort(np.abs(eigen[eigen.imag > 1e-3]))
    car = _car()
    expected = _quarter_car_eigenvalues(_value(car, "F_spring[1]") / G, _value(car, "m_unsprungFront"),
                                        _value(car, "k_front"), 1500.0, _value(car, "k_tyre"),
                                        _value(car, "d_tyre"))
    ride = np.sort(np.abs(expected[expected.imag > 1e-3]))
    assert len(linkage) == 2, f"two oscillating modes, got {eigen}"
    np.testing.assert_allclose(linkage, ride, rtol=0.03)
    assert 10 <= ride[1] / (2 * np.pi) <= 15
