"""Integers and Booleans defined by ordinary equations (compiler/structure/discrete.py)."""

import numpy as np

import mphlang


def test_a_definition_through_a_variable_that_alias_elimination_removes(tmp_path):
    """`Real x = 2*time` is eliminated after `n` and `high` are: their values are written in time
    (this was `the symbol x has no place in the generated code`)."""
    path = tmp_path / "Defined.mph"
    path.write_text("model Defined\n  Real x = 2*time;\n  Integer n = integer(3*x);\n  Boolean high = x > 1;\n"
                    "  annotation(experiment(StopTime = 1, Interval = 0.01));\nend Defined;\n")
    result = mphlang.load(path).simulate()
    assert result.status == "success"
    t = np.asarray(result.t)
    inside = np.abs(6 * t - np.round(6 * t)) > 1e-9  # away from the jumps of floor(6 t)
    np.testing.assert_array_equal(np.asarray(result["n"])[inside], np.floor(6 * t[inside]))
    away = np.abs(t - 0.5) > 1e-9
    np.testing.assert_array_equal(np.asarray(result["high"])[away] != 0, t[away] > 0.5)
