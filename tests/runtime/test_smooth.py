"""`smooth(n, e)` with n >= 1: the relations of e give no event indicators (Modelica §3.7.4.2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mphlang
from mphlang.compiler.codegen import generate
from mphlang.compiler.flatten import flatten
from mphlang.compiler.structure.analyze import analyze
from mphlang.lang.parser import parse

MODELS = Path(__file__).resolve().parent / "models"

SWITCHED = """
model Switched
  Real x(start = -1, fixed = true);
equation
  der(x) = 1 + smooth(ORDER, if x > 0 then x^2 else 0);
end Switched;
"""


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path / "cache"))


def _system(order: int):
    text = SWITCHED.replace("ORDER", str(order))
    return generate(analyze(flatten(parse(text, "Switched.mph"), "Switched"))).system


def test_smooth_relation_has_no_indicator_and_simulates_exactly():
    model = mphlang.load(MODELS / "SmoothSwitch.mph")
    assert model.system.event_indicators == []
    assert model.system.relations[0] == model.system.relations[1]  # no frozen relation either
    result = model.simulate(points=301)
    assert result.status == "success", result.message
    assert result.events == []
    t = np.asarray(result.t)
    exact = np.where(t < 1.0, t - 1.0, np.tan(t - 1.0))
    assert np.max(np.abs(result["x"] - exact)) < 1e-5


def test_smooth_of_order_zero_keeps_the_event():
    assert len(_system(0).event_indicators) == 1
    assert _system(2).event_indicators == []
