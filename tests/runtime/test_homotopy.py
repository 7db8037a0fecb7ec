"""`homotopy(actual, simplified)` end to end: the compiled simplified system starts initialization."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import mphlang
from mphlang.cli import main
from mphlang.runtime.initialization import InitializationError, initialize

MODELS = Path(__file__).resolve().parent / "models"
DIODE = MODELS / "HomotopyDiode.mph"


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path / "cache"))


def diode_voltage() -> float:
    """The operating point Is*(exp(v/Vt) - 1) = (V - v)/R, solved independently by bracketing."""
    return brentq(lambda v: 1e-12 * np.expm1(v / 0.025) - (10.0 - v) / 1000.0, 0.0, 10.0, xtol=1e-14)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # exp(400) squared in a norm
def test_actual_equations_alone_fail_from_the_start_values():
    system = mphlang.load(DIODE).system
    assert system.simplified is not None
    assert system.simplified.names == system.names
    with pytest.raises(InitializationError):
        initialize(system, 0.0)


def test_diode_initializes_through_the_simplified_system():
    model = mphlang.load(DIODE)
    result = model.simulate()
    assert result.status == "success", result.message
    v_star = diode_voltage()
    assert abs(v_star - 0.5742) < 1e-3  # the bracket found the forward-biased operating point
    assert abs(result["v"][0] - v_star) < 1e-9
    assert abs(result["i"][0] - (10.0 - v_star) / 1000.0) < 1e-12
    # the diode voltage is constant, so the low-pass output is v*(1 - exp(-t/tau))
    expected = v_star * (1.0 - np.exp(-np.asarray(result.t) / 0.1))
    assert np.max(np.abs(result["vc"] - expected)) < 1e-6
    assert np.max(np.abs(result["v"] - v_star)) < 1e-6  # dense output between steps, rtol 1e-8


def test_cli_simulate_passes_the_simplified_system(tmp_path, capsys):
    out = tmp_path / "diode.csv"
    assert main(["simulate", str(DIODE), "-o", str(out), "--no-progress"]) == 0
    assert capsys.readouterr().out.startswith("success")
    with open(out) as handle:
        rows = list(csv.DictReader(handle))
    assert abs(float(rows[0]["v"]) - diode_voltage()) < 1e-9


def test_homotopy_in_an_initial_equation():
    system = mphlang.load(MODELS / "HomotopyInitial.mph").system
    assert system.simplified.residual is system.residual  # no homotopy there: shared
    assert system.simplified.init_residual is not system.init_residual
    with pytest.raises(InitializationError):
        initialize(system, 0.0)
    y, yp = initialize(system, 0.0, simplified=system.simplified)
    assert abs(y[0] - 1.0) < 1e-12 and abs(yp[0] + 1.0) < 1e-12
    result = mphlang.load(MODELS / "HomotopyInitial.mph").simulate(rtol=1e-8)
    assert result.status == "success", result.message
    assert abs(result.final("x") - np.exp(-1.0)) < 1e-6
