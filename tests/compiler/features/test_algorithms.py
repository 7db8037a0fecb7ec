"""Algorithm sections in models and blocks (MLS chapter 11), end to end.

models/Algorithms.mph: every variable assigned by statements has a closed form of time,
computed here; the `while` model's cube root is compared with numpy's.
"""

from __future__ import annotations

import numpy as np
import pytest
from features_support import simulate

from mphlang.compiler.flatten import flatten
from mphlang.lang.parser import parse

TOL = 1e-6  # the models run at Tolerance = 1e-8


@pytest.fixture(scope="module")
def sections():
    return simulate("Algorithms", "Sections")


def test_statements_outside_when_match_the_closed_forms(sections):
    t = sections.t
    x = 2 * np.exp(-t)  # x := 2 in the initial algorithm
    assert sections["x"] == pytest.approx(x, rel=TOL)
    assert sections["s1.y"] == pytest.approx(np.clip(2 * np.sin(2 * np.pi * t), -0.5, 0.5), abs=1e-9)
    assert sections["s2.y"] == pytest.approx(np.clip(3 * np.cos(2 * np.pi * t), -1, 1), abs=1e-9)
    assert sections["sum3"] == pytest.approx(6 * x, rel=TOL)
    assert sections["prod"] == pytest.approx(x ** 3, rel=3 * TOL)


def test_a_multi_output_assignment(sections):
    x = sections["x"]
    inner = np.abs(7 * x / 2 - np.round(7 * x / 2)) > 1e-6  # away from the jumps of floor
    assert sections["q"][inner] == pytest.approx(np.floor(7 * x / 2)[inner])
    assert sections["r"][inner] == pytest.approx((7 * x - 2 * np.floor(7 * x / 2))[inner], abs=10 * TOL)


def test_when_statements_count_switch_and_reinit(sections):
    t = sections.t
    between = np.abs(t - np.round(t * 8) / 8) > 1e-9  # off the sample instants
    samples = np.floor((t - 0.125) / 0.25) + 1
    assert sections["c.n"][between] == pytest.approx(np.maximum(samples, 0)[between])
    stage = np.where(t < 0.3, 0, np.where(t < 0.6, 1, 2))
    off = (np.abs(t - 0.3) > 1e-9) & (np.abs(t - 0.6) > 1e-9)
    assert sections["stage"][off] == pytest.approx(stage[off])
    assert sections["v"][t < 0.5] == pytest.approx(1 - 2 * t[t < 0.5], abs=TOL)
    assert sections["v"][t > 0.5] == pytest.approx(1 - 2 * (t[t > 0.5] - 0.5), abs=TOL)


def test_a_while_loop_runs_as_generated_code():
    result = simulate("Algorithms", "WhileLoop")
    root = np.cbrt(8 * np.exp(-result.t))
    assert result["r"] == pytest.approx(root, rel=1e-6)
    assert result["p[3]"] == pytest.approx(root ** 3 + result.t, rel=1e-6)
    assert 1 <= result["iterations"][-1] <= 10


def test_the_outputs_of_an_algorithm_are_its_equations():
    flat = flatten(parse("""model T
  Real x = time;
  Real y, z;
algorithm
  y := x;
  if x > 1 then
    y := 2*x;
  end if;
  z := y + 1;
end T;""", "<t>"))
    texts = {eq.equation_text() for eq in flat.equations if eq.origin.detail == "algorithm"}
    assert texts == {"y = if 1 < x then 2*x else x", "z = (if 1 < x then 2*x else x) + 1"}
