"""Closed-form elimination of algebraic unknowns before code generation (compiler/structure/explicit.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mphlang

ROOT = Path(__file__).resolve().parents[3]
CASES = ROOT / "tests" / "compiler" / "models" / "ExplicitCases.mph"
SOLVERS = ["bdf", "radau"]


def _load(name):
    return mphlang.load(str(CASES), f"ExplicitCases.{name}")


def test_a_causal_chain_leaves_only_the_state():
    model = _load("Chain")
    assert list(model.system.names) == ["x"]
    assert {"a", "b", "c"} <= set(model.system.output_names)


@pytest.mark.parametrize("solver", SOLVERS)
def test_eliminated_variables_are_reported_exactly(solver):
    r = _load("Chain").simulate(stop=2, solver=solver, rtol=1e-8)
    x = np.exp(-r.t)  # der(x) = -(2x - x)
    np.testing.assert_allclose(r["x"], x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(r["a"], 2 * r["x"], rtol=1e-12)
    np.testing.assert_allclose(r["c"], r["x"], rtol=1e-12)


def test_an_implicit_equation_keeps_its_unknown():
    model = _load("Nonlinear")
    assert "z" in model.system.names
    r = model.simulate(stop=1, rtol=1e-8)
    np.testing.assert_allclose(r["z"] + 0.1 * np.sin(r["z"]), r["x"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_parameter_coefficient_is_divided_and_follows_p(solver):
    model = _load("Divided")
    assert list(model.system.names) == ["v"]
    r = model.simulate(stop=2, solver=solver, rtol=1e-8, params={"R": 2.0})
    tau = 2.0 * 0.5
    np.testing.assert_allclose(r["v"], np.exp(-r.t / tau), rtol=0, atol=1e-6)
    np.testing.assert_allclose(r["i"], r["v"] / 2.0, rtol=1e-12)


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_relation_of_an_eliminated_equation_still_makes_an_event(solver):
    model = _load("Switched")
    assert "s" not in model.system.names
    assert [i.description for i in model.system.event_indicators] in (["x > 0"], ["0 < x"])
    r = model.simulate(stop=2, solver=solver, points=201)
    assert r.stats["state_events"] == 1
    np.testing.assert_array_equal(r["s"], np.where(r["x"] > 0, 1.0, -1.0))


def test_mass_chain_has_two_unknowns_per_mass():
    model = mphlang.load(str(ROOT / "models" / "mechanical" / "MassChain.mph"))
    assert model.system.n == 2 * 10
    r = model.simulate(stop=20)
    # every spring carries F = 10 N at rest; link[i].f is a closed-form output
    np.testing.assert_allclose([r.final(f"link[{i}].f") for i in range(1, 11)], 10.0, rtol=1e-3)


def test_check_report_names_the_closed_form_variables():
    report = _load("Chain").check()  # c = b / 1 is an alias of b
    assert report["aliases_eliminated"] == 1
    assert sorted(report["closed_form"]) == ["a", "b"] == sorted(report["algebraics"])
    assert "2 solved in closed form, 0 left to the solver" in str(report)


@pytest.mark.parametrize("solver", SOLVERS)
def test_relations_of_time_alone_are_time_events_and_switch_at_the_instant(solver):
    r = _load("TimeSwitch").simulate(stop=1, solver=solver, points=21)
    assert r.stats["time_events"] == 2
    t = np.asarray(r.t)
    # `time > 0.5` holds its right limit from the event on: the output at t = 0.5 shows it
    np.testing.assert_array_equal(r["r"], np.where(t > 0.5 - 1e-12, 1.0, 0.0))
    np.testing.assert_allclose(r["g"], np.where(t > 0.25 - 1e-12, 1.0, -1.0) * r["x"], rtol=0, atol=1e-12)
