"""A subset of the mechanisms robustness matrix (benchmarks/mechanisms.py, issue 14), in-process.

Each cell simulates a benchmark mechanism over a short span at a tight tolerance and compares
the end point with an independent reference: the hand-written minimal-coordinate model of
benchmarks/minimal_coordinates.py solved by scipy's DOP853 (Radau for the stiff transistor
amplifier) at rtol = atol = 1e-12. The
measure is the IVP Test Set's mixed significant digits -log10 max |v - ref| / (1 + |ref|);
each cell must reach the matrix's goal for its tolerance (6 digits at 1e-8, 8 at 1e-10).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

import mphlang

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.fixture(scope="module")
def matrix():
    sys.path.insert(0, str(BENCHMARKS))  # mechanisms.py imports minimal_coordinates as a sibling
    try:
        spec = importlib.util.spec_from_file_location("benchmark_mechanisms", BENCHMARKS / "mechanisms.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # its dataclasses look their module up there
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCHMARKS))
    return module


_models: dict[str, object] = {}


def _case(matrix, name: str):
    case = next(c for c in matrix.CASES if c.name == name)
    if name not in _models:  # one compile per case for the whole module
        _models[name] = mphlang.load(case.path, case.model)
    return case, _models[name]


def _digits(matrix, name: str, solver: str, tol: float, stop: float) -> float:
    case, model = _case(matrix, name)
    result = model.simulate(stop=stop, solver=solver, rtol=tol, atol=tol, points=3)
    assert result.status == "success", result.message
    hand = case.hand()
    reference, _ = matrix.solve_hand(hand, stop, "Radau" if hand.stiff else "DOP853", 1e-12)
    return matrix.mixed_digits([result[v][-1] for v in case.names], reference)


@pytest.mark.parametrize("solver", ["bdf", "radau"])
def test_car_axis_starts_at_tight_tolerance(matrix, solver):
    """The car axis failed at t = 0 (the compiler's choice of states is singular at the
    consistent start: the road constraint does not involve yl at t = 0)."""
    assert _digits(matrix, "CarAxis", solver, 1e-8, 0.3) >= 6.0


@pytest.mark.parametrize(("name", "stop"), [("Andrews", 0.005), ("Transistor", 0.045)])
def test_radau_at_1e_10_does_not_collapse(matrix, name, stop):
    """Radau at rtol 1e-10 reduced h to 1e-16 (Andrews at t = 2.6e-11, the transistor amplifier
    at t = 0.042): its Newton corrections of accelerations and forces stalled at rounding level."""
    assert _digits(matrix, name, "radau", 1e-10, stop) >= 8.0
