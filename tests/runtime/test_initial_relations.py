"""initial() held like a relation of the equations: true in the initialization problem, false after.

The system is written by hand the way the generated code holds a relation: `if initial() then 2
else 0` reads p[1] (1.0 or 0.0), which `relation_values(..., initial=...)` computes.
"""

from __future__ import annotations

import numpy as np
from runtime_problems import make_system

from mphlang.runtime.simulate import simulate
from mphlang.runtime.system import SparsityPattern


def steady_start_system():
    """der(x) = -x + y, y = if initial() then 2 else 0, initial equation der(x) = 0.

    The initialization gives x = y = 2 (steady state with y = 2); from t0 on y = 0, so
    x = 2 exp(-t).
    """
    def residual(t, y, yp, p, u):
        return np.array([yp[0] + y[0] - y[1], y[1] - (2.0 if p[1] > 0.5 else 0.0)])

    def jacobian(t, y, yp, p, u):
        return np.array([[1.0, -1.0], [0.0, 1.0]]), np.array([[1.0, 0.0], [0.0, 0.0]])

    def relation_values(t, y, yp, p, u, initial=False):
        return np.array([1.0 if initial else 0.0])

    system = make_system(["x", "y"], [True, False], residual, jacobian, [0.0, 0.0], [0.0, 0.0],
                         fixed=[False, False], param_names=["k", "$initial"], p=[0.0, 0.0],
                         relations=(1, 2), relation_values=relation_values)
    pattern = SparsityPattern(rows=np.array([0]), cols=np.array([0]), shape=(1, 2))
    system.init_residual = lambda t, y, yp, p, u: np.array([yp[0]])
    system.init_jacobian = lambda t, y, yp, p, u: (np.array([0.0]), np.array([1.0]))
    system.init_y_pattern = system.init_yp_pattern = pattern
    return system


def test_initial_is_true_in_the_initialization_only():
    result = simulate(steady_start_system(), 0.0, 2.0, rtol=1e-8, atol=1e-10, points=41)
    assert result.status == "success", result.message
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["x"], 2 * np.exp(-t), rtol=1e-6)
    np.testing.assert_allclose(result["y"], 0.0, atol=1e-12)  # the right limit at t0 too
