"""The Python API of SPEC §4 in-process: load, flat, check, explain, simulate, linearize, reprs, plots."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

import mphlang
from mphlang.cli import ProgressBar
from mphlang.report import format_report

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
RLC = ROOT / "models" / "electrical" / "RLC.mph"
IO = HERE / "models" / "FirstOrderIO.mph"


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.delenv("DISPLAY", raising=False)


@pytest.fixture(scope="module")
def rlc():
    return mphlang.load(RLC)


def rlc_capacitor_voltage(t, R=10.0, L=10e-3, C=100e-6):
    """Step response of the series RLC (under-damped): v = 1 - e^(-a t) (cos wd t + a/wd sin wd t)."""
    a = R / (2 * L)
    wd = np.sqrt(1 / (L * C) - a * a)
    return 1 - np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t))


def test_printing_the_flat_model_gives_the_flatten_text(rlc):
    assert str(rlc.flat) == rlc.flat.pretty()
    assert str(rlc.flat).startswith("class RLC")
    assert "c.i = c.C*der(c.v);  // component (c) at Capacitor.mph:6" in str(rlc.flat)


def test_check_returns_the_report_that_prints_as_mph_check(rlc):
    report = rlc.check()
    assert report["states"] == ["l.i", "c.v"] and report["index"] == 1
    assert str(report) == format_report(report)
    assert json.loads(json.dumps(report)) == dict(report)  # JSON-able as `mph check --format json`


def test_explain_names_the_state_and_its_equation(rlc):
    text = rlc.explain("c.v")
    assert text.startswith("c.v: state") and "c.i = c.C*der(c.v)" in text
    assert "did you mean `c.v`" in rlc.explain("c.w")


def test_simulate_matches_the_analytic_rlc_step_response(rlc):
    result = rlc.simulate(stop=0.01, rtol=1e-8)
    assert result.status == "success"
    np.testing.assert_allclose(result["c.v"], rlc_capacitor_voltage(result.t), atol=1e-5)


def test_parameter_override_matches_the_analytic_response(rlc):
    result = rlc.simulate(stop=0.01, params={"r.R": 15.0}, rtol=1e-8, solver="radau")
    np.testing.assert_allclose(result["c.v"], rlc_capacitor_voltage(result.t, R=15.0), atol=1e-5)


def test_progress_hook_sees_time_advance_to_the_stop(rlc):
    seen = []
    result = rlc.simulate(stop=0.005, progress=seen.append)
    assert result.status == "success"
    assert len(seen) >= result.stats["steps"]  # at least once per step
    assert min(seen) >= 0.0 and max(seen) == pytest.approx(0.005, rel=1e-9)


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_draws_the_fraction_and_erases_itself():
    stream = FakeTerminal()
    bar = ProgressBar(0.0, 2.0, stream=stream, delay=0.0)
    bar(0.5)
    assert "[" + "#" * 8 + "-" * 22 + "]  25.0%" in stream.getvalue()
    bar(1.0)  # within 0.1 s of the last draw: not redrawn
    assert stream.getvalue().count("\r") == 1
    bar.close()
    assert stream.getvalue().endswith("\r")


def test_progress_bar_stays_silent_for_short_runs():
    stream = FakeTerminal()
    bar = ProgressBar(0.0, 1.0, stream=stream, delay=60.0)
    bar(0.5)
    bar.close()
    assert stream.getvalue() == ""


def test_inputs_as_functions_and_linearization_of_the_first_order_lag():
    model = mphlang.load(IO)
    result = model.simulate(stop=2.0, inputs={"u": lambda t: 1.0 if t > 1.0 else 0.0})
    late = result.t > 1.2
    np.testing.assert_allclose(result["x"][late], 1 - np.exp(-(result.t[late] - 1.0) / 0.5), atol=1e-4)
    lin = model.linearize(t=0.0, params={"T": 0.25})
    np.testing.assert_allclose([lin.A[0, 0], lin.B[0, 0], lin.C[0, 0], lin.D[0, 0]], [-4, 4, 2, 0], atol=1e-9)
    assert (lin.states, lin.inputs, lin.outputs) == (["x"], ["u"], ["y"])


def test_unknown_names_raise_model_usage_error(rlc):
    with pytest.raises(mphlang.ModelUsageError, match="did you mean `r.R`"):
        rlc.simulate(params={"r.r": 1.0})


def test_result_plot_has_one_line_per_variable(rlc):
    result = rlc.simulate(stop=0.005)
    figure = result.plot(["c.v", "l.i", "r.v"])
    lines = figure.axes[0].get_lines()
    assert [line.get_label() for line in lines] == ["c.v", "l.i", "r.v"]
    np.testing.assert_array_equal(lines[1].get_ydata(), result["l.i"])


def test_cli_plot_path_writes_the_figure_it_built(rlc, tmp_path):
    from mphlang.cli import _plot

    result = rlc.simulate(stop=0.005)
    figure = _plot(result, ["c.v", "l.i"], str(tmp_path / "p.png"), default_file="unused.png")
    assert len(figure.axes[0].get_lines()) == 2
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_result_writers_round_trip(rlc, tmp_path):
    result = rlc.simulate(stop=0.005, params={"r.R": 15.0})
    result.to_csv(tmp_path / "r.csv")
    result.to_mat(tmp_path / "r.mat")
    for path in ("r.csv", "r.mat"):
        back = mphlang.read_result(tmp_path / path)
        assert isinstance(back, mphlang.SimulationResult)
        np.testing.assert_array_equal(back["c.v"], result["c.v"])
        assert back.final("r.R") == 15.0
    frame = result.to_pandas()
    assert frame.index.name == "time" and list(frame["c.v"]) == list(result["c.v"])


def test_notebook_reprs(rlc):
    summary = rlc._repr_markdown_()
    assert summary.startswith("**RLC**: Series RLC circuit") and "| equations | 26 |" in summary
    assert "| StopTime | 0.02 |" in summary
    latex = rlc.flat._repr_latex_()
    assert latex.startswith("$$\\begin{align*}") and latex.count("&= 0") == 26
    assert rlc.flat._repr_markdown_().startswith("```modelica\nclass RLC")
    assert rlc.check()._repr_markdown_().startswith("```\nmodel RLC:")
    html = rlc.simulate(stop=0.001)._repr_html_()
    assert "<table>" in html and "<td>steps</td>" in html


def test_linearization_takes_the_branches_the_operating_point_makes_true():
    """The held relations (which `if` branch acts) are those of the consistent point, at the
    start and after a simulation to t: in contact A has the spring, in flight it has none."""
    model = mphlang.load(HERE / "models" / "ContactMass.mph")
    m, c, d = 2.0, 800.0, 8.0
    in_contact = [[0, 1], [-c / m, -d / m]]
    np.testing.assert_allclose(model.linearize(t=0.0).A, in_contact, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(model.linearize(t=0.5).A, in_contact, rtol=1e-9, atol=1e-9)
    flight = model.linearize(t=0.0, params={"x0": 0.05})
    np.testing.assert_allclose(flight.A, [[0, 1], [0, 0]], atol=1e-9)
