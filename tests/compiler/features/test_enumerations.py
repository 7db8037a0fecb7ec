"""Enumerations (MLS 4.8.5): `type E = enumeration(...)`, literals `E.one` holding ordinals, their
use in parameters, if-equations, discrete variables, array sizes and `for` ranges, `Integer(e)`;
misuse (a literal as a number, literals of another type, repeated or reserved literal names) is
refused where it is written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mphlang
from features_support import refused

MODEL = Path(__file__).parent / "models" / "Enumerations.mph"


@pytest.fixture(scope="module")
def result():
    return mphlang.load(MODEL, "Enumerations.M").simulate()


def test_an_enumeration_parameter_chooses_the_initialization(result):
    """f1 starts at x0 = 0.5 (InitialState), f2 in steady state x = u = 1 (the default SteadyState):
    x = 1 - 0.5 exp(-t/T) and x = 1 (closed form of T x' = 1 - x)."""
    assert result.status == "success"
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["f1.x"], 1 - 0.5 * np.exp(-t / 0.1), rtol=1e-4)
    np.testing.assert_allclose(result["f2.x"], 1.0, rtol=1e-9)
    assert result["f1.initType"][0] == 3 and result["f2.initType"][0] == 2  # the ordinals


def test_a_discrete_enumeration_switches_at_its_time_events(result):
    t, mode = np.asarray(result.t), np.asarray(result["mode"])
    expected = np.where(t < 0.5, 1, np.where(t < 0.8, 2, 3))
    away = (np.abs(t - 0.5) > 1e-9) & (np.abs(t - 0.8) > 1e-9)
    np.testing.assert_array_equal(mode[away], expected[away])
    np.testing.assert_array_equal(np.asarray(result["g"])[away], np.where(expected == 2, 1, 2)[away])


def test_arrays_sized_and_summed_over_an_enumeration(result):
    assert [result[f"gain[{k}]"][0] for k in (1, 2, 3)] == [0, 1, 2]
    assert result["total"][0] == 3


@pytest.mark.parametrize("declarations, code, fragment", [
    ("parameter Integer a = E.two;", "EF008", "`a` is an Integer, but it is bound to the enumeration literal"),
    ("parameter E a = F.two;", "EF008", "but it is bound to the enumeration literal `M.F.two`"),
    ("parameter E a = 2;", "EF008", "`a` is of type `M.E`, but it is bound to a number"),
    ("Real a = E.two + 1;", "EF008", "is an enumeration literal, not a number: use `Integer(M.E.two)`"),
    ("Boolean a = E.two == 2;", "EF008", "is an enumeration literal, compared with a number"),
    ("Boolean a = E.two == F.two;", "EF008", "are literals of different enumerations"),
    ("Integer a = Integer(2.5);", "EF105", "`Integer()` converts an enumeration value"),
])
def test_misused_literals_are_located(tmp_path, declarations, code, fragment):
    refused(tmp_path / "M.mph", "model M\n  type E = enumeration(one, two);\n  type F = enumeration(one, two);\n"
            f"  {declarations}\nend M;\n", 4, code, fragment)


@pytest.mark.parametrize("literals, fragment", [
    ("one, two, one", "the literal `one` is written twice in `E`"),
    ("low, max", "the literal `max` of `E` is the name of an attribute"),
])
def test_bad_literal_lists_are_refused(tmp_path, literals, fragment):
    refused(tmp_path / "M.mph", f"model M\n  type E = enumeration({literals});\n  E e = E.{literals.split(',')[0]};\n"
            "end M;\n", 2, "EI030", fragment)


@pytest.mark.parametrize("prefer, expected", [("true", "prefer"), ("false", "avoid")])
def test_state_select_chosen_by_a_parameter(tmp_path, prefer, expected):
    """The MSL media write `p(stateSelect = if preferredMediumStates then StateSelect.prefer else ...)`."""
    path = tmp_path / "M.mph"
    path.write_text(f"model M\n  parameter Boolean preferStates = {prefer};\n"
                    "  Real x(start = 1, fixed = true, stateSelect = if preferStates then StateSelect.prefer\n"
                    "         else StateSelect.avoid);\nequation\n  der(x) = -x;\nend M;\n")
    assert mphlang.load(path).flat.variables["x"].state_select == expected
