"""Frequency response against the RLC transfer function, poles, zeros, step, steady state."""

from __future__ import annotations

import numpy as np
import pytest

R, L, C = 10.0, 10e-3, 100e-6


def _transfer(s):
    return 1.0 / (L * C * s ** 2 + R * C * s + 1.0)


def test_bode_of_the_rlc_circuit_matches_its_transfer_function(rlc_filter):
    omega = np.logspace(1, 6, 200)
    bode = rlc_filter.linearize().bode(omega)
    exact = _transfer(1j * omega)
    assert np.max(np.abs(bode.magnitude - np.abs(exact)) / np.abs(exact)) < 1e-8
    assert np.max(np.abs(bode.phase - np.degrees(np.unwrap(np.angle(exact))))) < 1e-8
    assert bode.phase[-1] == pytest.approx(-180.0, abs=0.1)  # two poles


def test_poles_zeros_and_nyquist(rlc_filter):
    lin = rlc_filter.linearize()
    poles = np.sort_complex(lin.poles())
    assert np.allclose(poles, np.sort_complex(np.roots([L * C, R * C, 1.0])), rtol=1e-10)
    assert lin.zeros().size == 0
    current = rlc_filter.linearize(outputs=["l.i"])  # C s / (LC s^2 + RC s + 1): a zero at 0
    assert np.allclose(current.zeros(), [0.0], atol=1e-8)
    omega, g = lin.nyquist([1000.0])
    assert g[0] == pytest.approx(_transfer(1000j), rel=1e-10)


def test_step_response_is_the_second_order_step(rlc_filter):
    lin = rlc_filter.linearize()
    t = np.linspace(0, 0.01, 501)
    _, y = lin.step(t)
    w0, zeta = 1 / np.sqrt(L * C), R / 2 * np.sqrt(C / L)
    wd = w0 * np.sqrt(1 - zeta ** 2)
    exact = 1 - np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2) * np.sin(wd * t))
    assert np.max(np.abs(y[0] - exact)) < 1e-6


def test_scipy_and_control_objects(rlc_filter):
    lin = rlc_filter.linearize()
    assert np.allclose(lin.to_scipy().A, lin.A)
    control = pytest.importorskip("control")
    system = lin.to_control()
    assert isinstance(system, control.StateSpace)
    assert abs(complex(system(1000j))) == pytest.approx(abs(_transfer(1000j)), rel=1e-10)


def test_plots_are_written(rlc_filter, tmp_path):
    lin = rlc_filter.linearize()
    for kind in ("bode", "nyquist", "step"):
        getattr(lin, kind)(file=tmp_path / f"{kind}.png")
        assert (tmp_path / f"{kind}.png").stat().st_size > 1000


def test_steady_state_with_a_constant_input(rlc_filter):
    state = rlc_filter.steady_state(inputs={"u": 2.5})
    assert state["vc"] == pytest.approx(2.5, rel=1e-12)
    assert state["l.i"] == pytest.approx(0.0, abs=1e-12)
    assert state["der(c.v)"] == 0.0


def test_a_free_integrator_has_no_steady_state(motor):
    """The rotor angle integrates the speed: der(phi) = w = 0 contradicts the speed loop's 100 rad/s."""
    from mphlang import ModelUsageError

    with pytest.raises(ModelUsageError, match="no steady state found at t = 2"):
        motor.steady_state()


def test_frequency_response_needs_inputs(oscillator):
    with pytest.raises(ValueError, match="no inputs"):
        oscillator.linearize().bode()
