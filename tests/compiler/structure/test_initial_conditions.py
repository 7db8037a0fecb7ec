"""Over-determined initial conditions (SPEC §1.7): redundant ones left out with a warning when
they agree with the others, an error naming them when they do not.

The models: three inductors meeting at one node (their currents form a cut set, so only two
are states and `fixed = true` on all three says one thing twice), and the Cartesian pendulum
with both coordinates fixed (the rod length already ties them).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pytest

import mphlang
from mphlang.lang.diagnostics import CompileError

STAR_FILE = Path(__file__).parent / "models" / "InductorStar.mph"


PENDULUM = """model Pendulum
  parameter Real L = 1;
  parameter Real g = 9.81;
  Real x(start = 0.6, fixed = true);
  Real y(start = -0.8, fixed = true);
  Real vx(start = 0, fixed = true);
  Real vy(start = 0{vy_fixed});
  Real lambda;
equation
  der(x) = vx;
  der(y) = vy;
  der(vx) = -lambda*x;
  der(vy) = -lambda*y - g;
  x^2 + y^2 = L^2;
end Pendulum;
"""


def _model(tmp_path, name: str, text: str):
    path = tmp_path / f"{name}.mph"
    path.write_text(text)
    return mphlang.load(path)


@pytest.fixture(scope="module")
def star():
    """The consistent star, compiled and simulated once for the module."""
    model = mphlang.load(STAR_FILE)
    return model, model.simulate(stop=0.01)


def test_a_fixed_current_of_a_cut_set_is_left_out_with_a_warning(tmp_path, caplog):
    with caplog.at_level(logging.WARNING):
        model = mphlang.load(STAR_FILE)
        init = model.structured.init
    assert init.redundant == ("l1.i = I1 (start, fixed = true)",)
    assert sorted(model.structured.layout.y[i].name for i in init.fixed) == ["l2.i", "l3.i"]
    assert "warning[ES021]: redundant initial condition left out: l1.i = I1 (start, fixed = true)" in caplog.text


def test_the_star_starts_from_all_three_currents_and_keeps_the_node_law(star):
    _, result = star
    assert result["l1.i"][0] == pytest.approx(1.0, abs=1e-9)
    assert result["l2.i"][0] == pytest.approx(0.4, abs=1e-9)
    assert result["l3.i"][0] == pytest.approx(0.6, abs=1e-9)
    np.testing.assert_allclose(result["l1.i"], result["l2.i"] + result["l3.i"], atol=1e-8)


def test_currents_that_break_the_node_law_are_an_error_naming_all_three(tmp_path):
    with pytest.raises(CompileError) as info:
        text = STAR_FILE.read_text().replace("start = I1 - I2", "start = 0.5")
        assert _model(tmp_path, "InductorStar", text).structured is None
    text = str(info.value)
    assert "error[ES020]: inconsistent initial conditions" in text
    for condition in ("l1.i = I1 (start, fixed = true)", "l2.i = I2 (start, fixed = true)",
                      "l3.i = 0.5 (start, fixed = true)"):
        assert condition in text
    assert "is off by -0.1 where the others hold" in text
    assert "l1.n.i + l2.p.i + l3.p.i = 0" in text  # the node law that ties them


def test_both_pendulum_coordinates_and_velocities_fixed_consistently(tmp_path):
    model = _model(tmp_path, "Pendulum", PENDULUM.format(vy_fixed=", fixed = true"))
    assert model.structured.init.redundant == ("y = -0.8 (start, fixed = true)", "vy = 0 (start, fixed = true)")
    result = model.simulate(stop=0.5)
    assert (result["x"][0], result["y"][0]) == (pytest.approx(0.6, abs=1e-9), pytest.approx(-0.8, abs=1e-9))
    np.testing.assert_allclose(np.hypot(result["x"], result["y"]), 1.0, atol=1e-6)


def test_a_redundant_condition_does_not_count_towards_the_missing_ones(tmp_path):
    """x and y fixed, vy free: by counting nothing is missing, but y says nothing new, so the
    velocity vx (a state) is fixed to its start value."""
    text = PENDULUM.format(vy_fixed="").replace("vx(start = 0, fixed = true)", "vx(start = 0.3)")
    init = _model(tmp_path, "Pendulum", text).structured.init
    assert init.redundant == ("y = -0.8 (start, fixed = true)",)
    assert init.chosen == ("vx",)


def test_an_initial_equation_repeating_a_fixed_start_is_redundant(tmp_path):
    text = """model Decay
  Real x(start = 2, fixed = true);
initial equation
  x = 4/2;
equation
  der(x) = -x;
end Decay;
"""
    model = _model(tmp_path, "Decay", text)
    assert model.structured.init.redundant == ("x = 2 (start, fixed = true)",)
    result = model.simulate(stop=1.0)
    assert result["x"][-1] == pytest.approx(2 * math.exp(-1.0), rel=1e-4)
