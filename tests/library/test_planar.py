"""Planar multibody library against free flight, pendulum periods and closed-form loop equations.

Small mechanisms are in tests/library/models/PlanarTests.mph; the four-bar, the double
four-bar and the slider-crank are the example models of models/mechanical/, whose runs
(`example_result`) are shared with tests/e2e/test_models.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import ellipk

from library_support import (SKIP_REASON, assert_relation, circle_intersection, example_result,
                             pipeline_available, series, simulate, times)

pytestmark = pytest.mark.skipif(not pipeline_available(), reason=SKIP_REASON)

FILE = "PlanarTests.mph"
G = 9.81


def _crossing_times(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Times where x crosses zero downwards, linearly interpolated."""
    i = np.where((x[:-1] > 0) & (x[1:] <= 0))[0]
    return t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])


def _pendulum_period(length_eq: float, theta0: float) -> float:
    """Exact period of a pendulum of equivalent length L_eq: 4*sqrt(L_eq/g)*K(k^2), k = sin(theta0/2)."""
    return 4 * np.sqrt(length_eq / G) * ellipk(np.sin(theta0 / 2) ** 2)




def test_free_body_flies_a_parabola():
    r = simulate(FILE, "PlanarTests.FreeBody", stop=1)
    t = times(r)
    np.testing.assert_allclose(series(r, "body.r[1]"), t, atol=1e-7)
    np.testing.assert_allclose(series(r, "body.r[2]"), 1 + 2 * t - G / 2 * t**2, atol=1e-7)
    np.testing.assert_allclose(series(r, "body.phi"), 0.5 * t, atol=1e-7)
    assert_relation(series(r, "body.frame_a.y"), series(r, "body.r[2]"))


def test_prismatic_on_incline():
    # Along the 30 degree axis the body accelerates with g*sin(30 deg) downwards.
    r = simulate(FILE, "PlanarTests.Incline", stop=1)
    t = times(r)
    s = series(r, "slider.s")
    np.testing.assert_allclose(s, -0.5 * G * 0.5 * t**2, atol=1e-7)
    assert_relation(series(r, "slab.frame_a.x"), s * np.cos(np.pi / 6))
    assert_relation(series(r, "slab.frame_a.y"), s * np.sin(np.pi / 6))
    assert_relation(series(r, "slab.phi"), np.pi / 6)


def test_planar_spring_oscillates_about_static_equilibrium():
    # y_eq = -(s_rel0 + m*g/c) = -0.5981 m; w = sqrt(c/m) = 10 rad/s; released at y = -0.7 m.
    r = simulate(FILE, "PlanarTests.HangingSpring", stop=2)
    t = times(r)
    y_eq = -(0.5 + G / 100)
    np.testing.assert_allclose(series(r, "body.r[2]"), y_eq + (-0.7 - y_eq) * np.cos(10 * t), atol=1e-6)
    np.testing.assert_allclose(series(r, "body.r[1]"), 0.0, atol=1e-7)
    assert_relation(series(r, "spring.f"), 100 * (series(r, "spring.s_rel") - 0.5))


@pytest.mark.parametrize(("model", "length", "inertia", "theta0"), [
    ("PlanarTests.SmallPendulum", 0.5, 1e-4, 0.05),
    ("PlanarTests.LargePendulum", 1.0, 0.01, 2 * np.pi / 3),
])
def test_pendulum_period_and_energy(model, length, inertia, theta0):
    # A physical pendulum: L_eq = (I + m*L^2)/(m*L), m = 1 kg.
    r = simulate(FILE, model, stop=6 if theta0 > 1 else 3)
    t, x, y = times(r), series(r, "bob.frame_a.x"), series(r, "bob.frame_a.y")
    periods = np.diff(_crossing_times(t, x))
    assert len(periods) >= 1
    np.testing.assert_allclose(periods, _pendulum_period((inertia + length**2) / length, theta0), rtol=1e-4)
    phi = series(r, "joint.phi")
    # FixedTranslation kinematics, to 1e-5 of the length: the constraint holds to the solver tolerance.
    np.testing.assert_allclose(x, length * np.cos(phi), atol=1e-5 * length)
    np.testing.assert_allclose(y, length * np.sin(phi), atol=1e-5 * length)
    energy = G * y + 0.5 * (series(r, "bob.v[1]") ** 2 + series(r, "bob.v[2]") ** 2) + 0.5 * inertia * series(r, "bob.w") ** 2
    # Energy to 1e-5 of m*g*L: BDF at rtol 1e-8 is not symplectic, and the reported body
    # velocities come from the output interpolation.
    np.testing.assert_allclose(energy, energy[0], atol=1e-5 * length * G)


def _four_bar():
    """The example's own run: 3 s at rtol 1e-8, about three crank revolutions."""
    return example_result("mechanical/FourBar.mph")


def test_four_bar_follows_the_loop_equations():
    a, b, c, d = 0.2, 0.5, 0.45, 0.55
    r = _four_bar()
    theta = series(r, "jointA.phi")
    b_point = (a * np.cos(theta), a * np.sin(theta))
    c_x, c_y = circle_intersection(b_point, b, (d, 0.0), c)
    np.testing.assert_allclose(series(r, "rocker.frame_a.x"), c_x, atol=1e-6)
    np.testing.assert_allclose(series(r, "rocker.frame_a.y"), c_y, atol=1e-6)
    assert theta[-1] - theta[0] > 2 * np.pi  # the crank turns over, the rocker rocks


def test_four_bar_keeps_its_kinetic_energy():
    # The body velocities are algebraic (dummy derivatives): reported from the interpolation.
    r = _four_bar()
    links = {"crank": (0.2, 1e-3), "coupler": (0.5, 1e-2), "rocker": (0.45, 8e-3)}
    kinetic = sum(0.5 * m * (series(r, f"{n}.body.v[1]") ** 2 + series(r, f"{n}.body.v[2]") ** 2)
                  + 0.5 * inertia * series(r, f"{n}.body.w") ** 2 for n, (m, inertia) in links.items())
    np.testing.assert_allclose(kinetic, kinetic[0], rtol=1e-5)  # no gravity, no friction


def test_double_four_bar_follows_both_loops():
    # 1 s, as tests/e2e/test_models.py: one crank revolution takes 0.87 s and the motion repeats
    # with it (one degree of freedom, no friction), so every configuration of both loops is passed.
    r = example_result("mechanical/DoubleFourBar.mph", stop=1.0)
    theta = series(r, "jointA.phi")
    c_x, c_y = circle_intersection((0.2 * np.cos(theta), 0.2 * np.sin(theta)), 0.5, (0.55, 0.0), 0.45)
    np.testing.assert_allclose(series(r, "rocker.frame_a.x"), c_x, atol=1e-6)
    # The extension continues the rocker past D by 0.2 m; the second loop closes on G = (1, -0.3).
    rocker_dir = np.arctan2(-c_y, 0.55 - c_x)
    e_x, e_y = 0.55 + 0.2 * np.cos(rocker_dir), 0.2 * np.sin(rocker_dir)
    np.testing.assert_allclose(series(r, "coupler2.frame_a.x"), e_x, atol=1e-6)
    f_x, f_y = circle_intersection((e_x, e_y), 0.3, (1.0, -0.3), 0.3)
    np.testing.assert_allclose(series(r, "rocker2.frame_a.x"), f_x, atol=1e-6)
    np.testing.assert_allclose(series(r, "rocker2.frame_a.y"), f_y, atol=1e-6)


def test_slider_crank_position():
    a, b = 0.1, 0.3
    r = example_result("mechanical/SliderCrank.mph")  # the example's 2 s at rtol 1e-8
    theta = series(r, "crankJoint.phi")
    expected = a * np.cos(theta) + np.sqrt(b**2 - (a * np.sin(theta)) ** 2)
    # To 1e-6 m as the four-bar: the crank angle is algebraic (the states are the slider's),
    # reported from the output interpolation.
    np.testing.assert_allclose(series(r, "guide.s"), expected, atol=1e-6)
    np.testing.assert_allclose(series(r, "piston.frame_a.y"), 0.0, atol=1e-7)
    assert theta[-1] > 4 * np.pi
