"""Forward sensitivities equal central differences of whole simulations (issue 15's must-show).

Each case: the staggered-corrector sensitivities of a few outputs with respect to parameters,
against (y(p + h) - y(p - h)) / 2h with h = 1e-4 p of two simulations at rtol 1e-10 (their
noise, about rtol / 1e-4 = 1e-6, and the truncation error h^2 are well under the tolerance),
to 1e-5 relative to the largest value of each difference.
"""

from __future__ import annotations

import numpy as np
import pytest

from mphlang.runtime.analysis.runs import run_once

TOL = 1e-5
RUN = {"points": 201, "rtol": 1e-10, "atol": 1e-12}


def _check_against_differences(model, params, outputs, stop, solver, fd_solver=None):
    sens = model.sensitivities(params, outputs, stop=stop, solver=solver, **RUN)
    assert sens.status == "success", sens.result.message
    settings = model.settings(stop=stop, solver=fd_solver or solver, **RUN)
    values = dict(zip(model.system.param_names, model.system.p))
    for name in params:
        h = 1e-4 * abs(values[name])
        plus = run_once(model.system, settings, {name: values[name] + h})
        minus = run_once(model.system, settings, {name: values[name] - h})
        for output in outputs:
            fd = (plus[output] - minus[output]) / (2 * h)
            error = np.max(np.abs(sens[output, name] - fd)) / np.max(np.abs(fd))
            assert error < TOL, f"d({output})/d({name}) with {solver}: relative error {error:.2e}"
    return sens


@pytest.mark.parametrize("solver", ["bdf", pytest.param("radau", marks=pytest.mark.slow)])
def test_damped_oscillator(oscillator, solver):
    _check_against_differences(oscillator, ["springDamper.d", "springDamper.c", "mass.m"],
                               ["mass.s", "mass.v", "springDamper.f"], 2.0, solver)


def test_rlc_circuit(rlc):
    _check_against_differences(rlc, ["r.R", "l.L", "c.C"], ["c.v", "l.i", "r.v"], 0.02, "bdf")


def test_dc_motor_across_time_events(motor):
    """Two time events (reference step at 0.1 s, load at 1 s); the reference's startTime moves one."""
    _check_against_differences(motor, ["controller.k", "rotor.J", "speedReference.startTime"],
                               ["rotor.w", "armatureInductance.i", "controller.y"], 1.5, "bdf")


@pytest.mark.parametrize("solver", ["bdf", pytest.param("radau", marks=pytest.mark.slow)])
def test_cartesian_pendulum_across_a_switch_of_its_state_set(pendulum, solver):
    """Index 3: the state set {x, y} switches its dummy once before 0.8 s; s = dy/dp keeps its history.

    The differences come from Radau runs: BDF's own runs at rtol 1e-10 differ by about 1e-5
    relative after the division by 2h (the sensitivities of both solvers agree to 1e-8)."""
    sens = _check_against_differences(pendulum, ["L"], ["x", "y", "lambda"], 0.8, solver, fd_solver="radau")
    assert sens.result.stats["state_switches"] >= 1


def test_criterion_gradient_from_sensitivities(oscillator):
    """d/dd of the integral of s^2 equals the derivative of its closed form x0^2 (1 + 4 z^2) / (4 z w)."""
    import mphlang.criteria as criteria

    sens = oscillator.sensitivities(["springDamper.d"], stop=4.0, points=4001, rtol=1e-9, atol=1e-11,
                                    fixed={"springDamper.d": 4.0})  # the tail after 4 s: exp(-16)
    value, grad = criteria.parse("integral(mass.s^2)").value_and_gradient(sens)
    w, x0, d = 10.0, 0.1, 4.0
    zeta = d / (2 * w)
    assert value == pytest.approx(x0 ** 2 * (1 + 4 * zeta ** 2) / (4 * zeta * w), rel=1e-4)
    exact = x0 ** 2 / w * (-1 / (4 * zeta ** 2) + 1) / (2 * w)
    assert grad[0] == pytest.approx(exact, rel=1e-4)


def test_structural_and_unknown_parameters_are_refused(oscillator):
    from mphlang import ModelUsageError

    with pytest.raises(ModelUsageError, match="no parameter `springDamper.dd`"):
        oscillator.sensitivities(["springDamper.dd"])
    with pytest.raises(ModelUsageError, match="no variable `mass.ss`"):
        oscillator.sensitivities(["springDamper.d"], outputs=["mass.ss"])
