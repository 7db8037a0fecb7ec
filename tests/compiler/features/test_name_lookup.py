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
