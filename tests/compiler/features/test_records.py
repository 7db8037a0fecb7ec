"""Record values (compiler/records.py, MLS 12.6): a record used as a value in bindings, modifiers and
equations, record constructors, records as inputs and outputs of inlined functions; each checked by simulating
(the values are closed-form functions of time) and each misuse by its located message."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mphlang
from features_support import refused

MODEL = Path(__file__).parent / "models" / "Records.mph"


@pytest.fixture(scope="module")
def records():
    return mphlang.load(MODEL).simulate()


@pytest.mark.parametrize("name, value", [
    ("r2.a", lambda t: t), ("r2.b", lambda t: 2 + 0 * t),
    ("r3.a", lambda t: -t), ("r3.b", lambda t: 2 + 0 * t),
    ("r4.a", lambda t: 2 * t), ("r4.b", lambda t: 3 + 0 * t),
    ("rs[1].a", lambda t: t), ("rs[2].a", lambda t: 3 + 0 * t), ("rs[2].b", lambda t: 4 + 0 * t),
    ("pair.first.a", lambda t: 1 + 0 * t), ("pair.first.b", lambda t: t), ("pair.second.a", lambda t: -t),
    ("w", lambda t: t + 20 + 7), ("v", lambda t: 5 + 60 + 7 + 0 * t),
    ("made.a", lambda t: t), ("r5.a", lambda t: t), ("r5.b", lambda t: -t),
])
def test_record_values_reach_every_field(records, name, value):
    assert records.status == "success"
    t = np.asarray(records.t)
    np.testing.assert_allclose(np.asarray(records[name]), value(t), rtol=1e-12, atol=1e-12)


def test_a_record_output_built_in_branches_keeps_the_declared_value_where_not_assigned(records):
    t, b = np.asarray(records.t), np.asarray(records["made.b"])
    np.testing.assert_allclose(b[t < 0.5 - 1e-9], 2.0)
    np.testing.assert_allclose(b[t > 0.5 + 1e-9], 3 * t[t > 0.5 + 1e-9], rtol=1e-12)


def test_an_outer_record_binding_overrides_the_fields_own_modifiers(tmp_path):
    """MLS 7.2.3's merging example: `extends C3(x5 = x3)` over `parameter C1 x5(a = 5)` gives x5.a = x3.a."""
    path = tmp_path / "Merge.mph"
    path.write_text("model Merge\n  record C1\n    parameter Real a;\n  end C1;\n  record C3\n    parameter C1 x3;\n"
                    "    parameter C1 x5(a = 5);\n  end C3;\n  record C4\n    extends C3(x3(a = 33), x5 = x3);\n"
                    "  end C4;\n  C4 c4;\n  Real y = c4.x5.a*time;\nend Merge;\n")
    result = mphlang.load(path).simulate(stop=1, points=3)
    assert result["c4.x5.a"][0] == 33 and result["y"][-1] == pytest.approx(33)


@pytest.mark.parametrize("equation, code, fragment", [
    ("x = sin(r);", "EF101", "a record (`M.R`) is no number: use its fields"),
    ("x = r + 1;", "EF101", "a record (`M.R`) is no number"),
    ("x = r;", "EF008", "a record equated to something else"),
    ("r = R(a = 1, d = 2);", "EF105", "has no input `d`"),
    ("r = R(b = 1);", "EF105", "input `a` of `M.R` is not given"),
])
def test_misused_records_are_located(tmp_path, equation, code, fragment):
    refused(tmp_path / "M.mph", "model M\n  record R\n    Real a;\n    Real b = 2;\n  end R;\n  R r;\n  Real x;\n"
            f"equation\n  {equation}\nend M;\n", 9, code, fragment)


def test_a_record_bound_to_a_number_is_located(tmp_path):
    refused(tmp_path / "M.mph", "model M\n  record R\n    Real a;\n  end R;\n  R r = 3;\nend M;\n", 5, "EF101",
            "is no record value")


def test_a_function_reads_an_element_of_an_array_field_of_a_record_input(tmp_path):
    path = tmp_path / "M.mph"
    path.write_text("model M\n  record R\n    Real T[2, 2];\n  end R;\n  function corner\n    input R r;\n"
                    "    output Real y;\n  algorithm\n    y := r.T[1, 2] + 10*r.T[2, 1];\n  end corner;\n"
                    "  R q(T = {{1, 2*time}, {3, 4}});\n  Real y = corner(q);\n"
                    "  annotation(experiment(StopTime = 1, Interval = 0.1));\nend M;\n")
    result = mphlang.load(path).simulate()
    np.testing.assert_allclose(result["y"], 2 * np.asarray(result.t) + 30, rtol=1e-12)
