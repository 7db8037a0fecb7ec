"""Conditional components (MLS 4.4.5), checked against the closed form of an RC discharge,
v = exp(-t / (R C)), with the absent resistor's branch removed and the present one in parallel."""

from __future__ import annotations

import numpy as np
import pytest

import mphlang
from features_support import MODELS, refused, simulate


@pytest.mark.parametrize("model, tau", [("Discharge", 1.0), ("Parallel", 0.5)])
def test_the_condition_chooses_the_circuit(model, tau):
    result = simulate("Conditional", model)
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["c.v"], np.exp(-t / tau), rtol=1e-5, atol=1e-7)
    assert any(n.startswith("r2.") for n in result.trajectory_names) == (model == "Parallel")


def test_a_condition_set_by_the_enclosing_modifier():
    result = simulate("Conditional", "Banks")
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["c1.v"], np.exp(-t), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(result["c2.v"], np.exp(-2 * t), rtol=1e-5, atol=1e-7)
    assert not any(n.startswith("single.extra") for n in result.trajectory_names)


def test_the_condition_is_structural():
    model = mphlang.load(MODELS / "Conditional.mph", "Conditional.Discharge")
    assert "useR2" in model.structural_parameters()


@pytest.mark.parametrize("declaration, use, line, fragment", [
    ("Real x if true;", "x = 1;", 4, "`x` is a conditional component: it can only be modified or used in `connect`"),
    ("Real x if false;", "x = 1;", 4, "`x` is a conditional component whose condition is false"),
    ("Real x if 1;", "", 2, "the condition of `x` must be a Boolean scalar, got `1`"),
    ("Real x if {true, false};", "", 2, "must be a Boolean scalar"),
])
def test_misuse_is_located(tmp_path, declaration, use, line, fragment):
    refused(tmp_path / "M.mph", f"model M\n  {declaration}\nequation\n  {use}\nend M;\n", line, "EI032", fragment)


def test_a_condition_that_is_not_a_parameter_is_located(tmp_path):
    refused(tmp_path / "M.mph", "model M\n  Boolean b = time > 1;\n  Real x if b;\nend M;\n", 3, "EI003",
            "the condition of `x` must be known while flattening")


def test_a_function_cannot_have_a_conditional_component(tmp_path):
    refused(tmp_path / "M.mph", "model M\n  function f\n    input Real u;\n    output Real y if true;\n  algorithm\n"
            "    y := u;\n  end f;\n  Real z = f(time);\nend M;\n", 4, "EI021",
            "a function cannot have conditional components")
