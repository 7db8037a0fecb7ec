"""A function named through a component (MLS 5.3.2): `g.f(x)` looks `f` up in the class of `g`."""

from __future__ import annotations

import numpy as np

import mphlang
from features_support import refused

GAIN = """model M
  model Gain
    parameter Real k = 3;
    function f
      input Real u;
      output Real y;
    algorithm
      y := 3*u;
    end f;
    package Nested
      function twice
        input Real u;
        output Real y = 2*u;
      algorithm
      end twice;
    end Nested;
  end Gain;
  Gain g;
  {use}
  annotation(experiment(StopTime = 1, Interval = 0.1));
end M;
"""


def test_a_function_through_a_component_and_its_nested_classes(tmp_path):
    path = tmp_path / "M.mph"
    path.write_text(GAIN.format(use="Real x = g.f(time) + g.Nested.twice(time);"))
    result = mphlang.load(path).simulate()
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["x"], 5 * t, rtol=1e-9, atol=1e-12)


def test_a_function_through_an_array_component_is_located(tmp_path):
    text = GAIN.format(use="Real x = g.f(time);").replace("Gain g;", "Gain g[2];")
    refused(tmp_path / "M.mph", text, 19, "EN002", "`g` is an array (MLS 5.3.2)")


def test_a_protected_function_through_a_component_is_located(tmp_path):
    text = GAIN.format(use="Real x = g.f(time);").replace("    function f\n", "  protected\n    function f\n", 1)
    text = text.replace("    package Nested", "  public\n    package Nested", 1)
    refused(tmp_path / "M.mph", text, 21, "EN006", "`f` is protected in `M.Gain`")


def test_a_function_redeclared_in_an_extends_clause_is_the_one_called(tmp_path):
    path = tmp_path / "M.mph"
    path.write_text("model M\n  model A\n    replaceable function f\n      input Real u;\n      output Real y;\n"
                    "    algorithm\n      y := u;\n    end f;\n  end A;\n  model B\n"
                    "    extends A(redeclare function f = triple);\n    function triple\n      input Real u;\n"
                    "      output Real y;\n    algorithm\n      y := 3*u;\n    end triple;\n  end B;\n  B b;\n"
                    "  Real x = b.f(time);\n  annotation(experiment(StopTime = 1, Interval = 0.1));\nend M;\n")
    result = mphlang.load(path).simulate()
    np.testing.assert_allclose(result["x"], 3 * np.asarray(result.t), rtol=1e-9, atol=1e-12)


def test_a_class_alias_of_a_function_is_not_a_function(tmp_path):
    refused(tmp_path / "M.mph", "model M\n  function f\n    input Real u;\n    output Real y = u;\n  algorithm\n"
            "  end f;\n  class g = f;\n  Real x = g(time);\nend M;\n", 8, "EN002", "`g` is a class, not a function")


def test_each_gives_an_array_value_to_every_element_of_an_array_of_components(tmp_path):
    path = tmp_path / "M.mph"
    path.write_text("model M\n  model C\n    parameter Real a[3];\n    parameter Real d;\n  end C;\n"
                    "  C c[2](each a = {1, 2, 3}, d = {4, 5});\n  Real s = sum(c[2].a) + c[1].d;\n"
                    "  annotation(experiment(StopTime = 1));\nend M;\n")
    assert mphlang.load(path).simulate()["s"][-1] == 10


def test_a_function_takes_its_causality_from_a_short_type(tmp_path):
    path = tmp_path / "M.mph"
    path.write_text("model M\n  type In = input Real;\n  type Out = output Real[2];\n  function f\n    In u;\n"
                    "    Out y;\n  algorithm\n    y := {u, 2*u};\n  end f;\n  Real x[2] = f(time);\n"
                    "  annotation(experiment(StopTime = 1, Interval = 0.5));\nend M;\n")
    result = mphlang.load(path).simulate()
    np.testing.assert_allclose(result["x[2]"], 2 * np.asarray(result.t), rtol=1e-12)
