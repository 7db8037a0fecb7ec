"""Structure of the library's high-index models, loaded from their .mph files.

Each model is checked for its index, which equations index reduction
differentiated and how often, and which variables became states; the
number of states is twice the mechanism's degrees of freedom, and a
capacitor (inductor) forced by a source is no state.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pytest

import mphlang
from mphlang.report import check_report

MODELS = Path(__file__).parents[3] / "models"


@cache
def structured(model: str):
    return mphlang.load(MODELS / model).structured


def differentiated(model: str) -> dict[str, int]:
    """Equation text -> times differentiated."""
    return {d.equation.text: d.times for d in structured(model).differentiated}


def states(model: str) -> set[str]:
    return {s.name for s in structured(model).layout.states}


def test_series_rlc_is_index_one_with_the_capacitor_voltage_and_inductor_current_as_states():
    assert structured("electrical/RLC.mph").index == 1
    assert states("electrical/RLC.mph") == {"c.v", "l.i"}
    assert differentiated("electrical/RLC.mph") == {}
    assert structured("electrical/RLC.mph").layout.dummy_derivatives == ()


def test_capacitors_in_parallel_across_a_voltage_source_are_index_two_without_capacitor_states():
    model = "electrical/CapacitorLoop.mph"
    assert structured(model).index == 2
    assert not {name for name in states(model) if name.startswith(("c1.", "c2."))}
    assert states(model) == set()  # the source forces both voltages: nothing is integrated
    assert differentiated(model) == {"source.v = -source.n.v + source.p.v": 1,
                                     "c1.v = -c1.n.v + c1.p.v": 1, "c2.v = -c2.n.v + c2.p.v": 1}
    dummies = {s.name for s in structured(model).layout.dummy_derivatives}
    assert {"der(c1.v)", "der(c2.v)"} <= dummies


def test_inductors_in_series_with_a_current_source_are_index_two_without_inductor_states():
    model = "electrical/InductorCutset.mph"
    assert structured(model).index == 2
    assert states(model) == set()
    assert differentiated(model) == {"0 = source.n.i + source.p.i": 1, "0 = l1.n.i + l1.p.i": 1}
    assert {s.name for s in structured(model).layout.dummy_derivatives} == {"der(l1.i)", "der(l2.i)"}


def test_cartesian_pendulum_is_index_three_with_one_coordinate_and_its_velocity_as_states():
    model = "mechanical/CartesianPendulum.mph"
    assert structured(model).index == 3
    assert states(model) in ({"x", "vx"}, {"y", "vy"})
    assert differentiated(model) == {"x**2 + y**2 = L**2": 2, "der(x) = vx": 1, "der(y) = vy": 1}
    # the constraint, its first and its second derivative are all in the index-1 system
    texts = [eq.text for eq in structured(model).equations]
    assert "x**2 + y**2 = L**2" in texts and "der(x**2 + y**2 = L**2)" in texts
    assert "der(der(x**2 + y**2 = L**2))" in texts


@pytest.mark.parametrize("model", ["mechanical/PlanarPendulum.mph", "mechanical/FourBar.mph"])
def test_planar_mechanisms_with_one_degree_of_freedom_have_two_states(model):
    result = structured(model)
    assert result.index == 3
    assert len(result.layout.states) == 2
    times = differentiated(model)
    # position constraints of the bars twice, velocity definitions of the bodies once
    assert max(times.values()) == 2
    assert all(times[t] == 2 for t in times if ".r0[" in t and "= " in t and "der(" not in t)
    assert all(times[t] == 1 for t in times if "der(" in t)
    assert len(result.layout.y) == len(result.equations) + result.layout.n_set_rows


def test_four_bar_differentiates_every_bar_of_the_loop():
    bars = {d.equation.origin.component for d in structured("mechanical/FourBar.mph").differentiated
            if d.times == 2}
    for body in ("crank", "coupler", "rocker"):
        assert {f"{body}.toCentre", f"{body}.toEnd"} <= bars


def test_check_report_has_the_keys_of_the_issue_and_consistent_values():
    model = mphlang.load(MODELS / "mechanical/CartesianPendulum.mph")
    report = check_report(model.flat, model.structured)
    assert {"equations", "unknowns", "states", "algebraics", "index", "differentiated",
            "dummy_derivatives", "blt", "init"} <= set(report)
    assert (report["equations"], report["unknowns"], report["index"]) == (5, 5, 3)
    assert len(report["states"]) == 2
    assert len(report["states"]) + len(report["algebraics"]) == \
        len(model.structured.equations) + model.structured.layout.n_set_rows
    assert {(d["equation"], d["times"]) for d in report["differentiated"]} == {
        ("x**2 + y**2 = L**2", 2), ("der(x) = vx", 1), ("der(y) = vy", 1)}
    assert len(report["dummy_derivatives"]) == 4
    assert {"blocks", "largest", "torn"} <= set(report["blt"])
    assert report["blt"]["blocks"] == len(model.structured.blocks)
    assert report["blt"]["largest"] == max(len(b.eqs) for b in model.structured.blocks)
    assert {"fixed", "guessed"} <= set(report["init"])
    assert set(report["init"]["fixed"]) == {"x", "vx"}  # as written: fixed = true
    assert "lambda" not in report["init"]["guessed"]  # no start value: no guess to report


def test_check_json_of_the_capacitor_loop(capsys, tmp_path, monkeypatch):
    """`mph check --format json`: the index-2 facts as printed for the user."""
    import json

    from mphlang.cli import main

    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path))
    assert main(["check", str(MODELS / "electrical/CapacitorLoop.mph"), "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["index"] == 2 and report["states"] == []
    assert report["equations"] == report["unknowns"] == 26
    assert sorted((d["equation"], d["times"]) for d in report["differentiated"]) == [
        ("c1.v = -c1.n.v + c1.p.v", 1), ("c2.v = -c2.n.v + c2.p.v", 1),
        ("source.v = -source.n.v + source.p.v", 1)]
    assert all(d["location"].endswith("OnePort.mph:8:3") for d in report["differentiated"])
    assert {"der(c1.v)", "der(c2.v)"} <= set(report["dummy_derivatives"])
    assert report["blt"]["blocks"] == len(report["algebraics"]) and report["blt"]["torn"] == []
    assert report["init"]["fixed"] == [] and "c1.v" in report["init"]["guessed"]
