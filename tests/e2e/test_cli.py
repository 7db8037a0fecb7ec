"""Every `mph` command, including the error exits.

One test per command runs the installed console script in a subprocess (`mph_subprocess`,
with a fresh generated-code cache); the others call the same entry point in-process (`mph`,
tests/conftest.py), sharing the session's cache.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.io


ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
RLC = ROOT / "models" / "electrical" / "RLC.mph"
IO = HERE / "models" / "FirstOrderIO.mph"


def _csv(path):
    with open(path) as handle:
        header = handle.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


def test_check_reports_counts_index_and_states(mph_subprocess):
    done = mph_subprocess("check", RLC)
    assert done.returncode == 0, done.stderr
    assert "DAE index before reduction: 1" in done.stdout
    assert "states (2): l.i, c.v" in done.stdout


def test_check_json_has_the_documented_keys(mph):
    done = mph("check", RLC, "--format", "json")
    report = json.loads(done.stdout)
    for key in ("equations", "unknowns", "states", "algebraics", "index", "differentiated",
                "dummy_derivatives", "blt", "init"):
        assert key in report
    assert report["index"] == 1 and report["equations"] == report["unknowns"]


def test_flatten_tags_equations_with_their_origin(mph_subprocess):
    done = mph_subprocess("flatten", RLC)
    assert done.returncode == 0, done.stderr
    assert "connect(" in done.stdout or "connection" in done.stdout
    assert "Resistor.mph" in done.stdout and "OnePort.mph" in done.stdout


def test_simulate_writes_csv_matching_the_analytic_first_order_response(mph_subprocess, tmp_path):
    done = mph_subprocess("simulate", IO, "--input", "u=1", "-o", "out.csv")
    assert done.returncode == 0, done.stderr
    assert "success" in done.stdout and "steps" in done.stdout
    columns = _csv(tmp_path / "out.csv")
    t = columns["time"]
    np.testing.assert_allclose(columns["x"], 1 - np.exp(-t / 0.5), atol=1e-5)
    np.testing.assert_allclose(columns["y"], 2 * columns["x"], rtol=1e-6, atol=1e-9)  # y is Newton-solved


def test_simulate_parameter_override_and_mat_output(mph, tmp_path):
    done = mph("simulate", IO, "--input", "u=1", "-p", "T=0.25", "--stop", "1", "-o", "out.mat")
    assert done.returncode == 0, done.stderr
    mat = scipy.io.loadmat(tmp_path / "out.mat")
    assert "data_2" in mat and "name" in mat


def test_simulate_input_from_csv_table(mph, tmp_path):
    (tmp_path / "u.csv").write_text("0,0\n1,0\n1.000001,1\n2,1\n")
    done = mph("simulate", IO, "--input", "u=u.csv", "-o", "out.csv")
    assert done.returncode == 0, done.stderr
    columns = _csv(tmp_path / "out.csv")
    t, x = columns["time"], columns["x"]
    assert np.max(np.abs(x[t < 1])) < 1e-8
    late = t > 1.5
    np.testing.assert_allclose(x[late], 1 - np.exp(-(t[late] - 1.000001) / 0.5), atol=2e-4)


def test_linearize_prints_matrices_and_eigenvalues(mph_subprocess):
    done = mph_subprocess("linearize", IO)
    assert done.returncode == 0, done.stderr
    assert "x (states):  x" in done.stdout and "u (inputs):  u" in done.stdout
    assert "y (outputs): y" in done.stdout
    # A = -1/T, B = 1/T, C = 2, D = 0 with T = 0.5, as labelled one-by-one tables
    assert "A (1 x 1)\n         x\nder(x)  -2\n" in done.stdout
    assert "B (1 x 1)\n        u\nder(x)  2\n" in done.stdout
    assert "C (1 x 1)\n   x\ny  2\n" in done.stdout and "D (1 x 1)\n   u\ny  0\n" in done.stdout
    assert done.stdout.split("eigenvalues:")[1].split("\n")[2].split() == ["-2", "2", "1", "0.31831"]


def test_linearize_gives_natural_frequency_and_damping_of_the_oscillator(mph):
    done = mph("linearize", ROOT / "models" / "mechanical" / "DampedOscillator.mph")
    assert done.returncode == 0, done.stderr
    # m = 1, c = 100, d = 2: A = [[0, 1], [-100, -2]]; wn = 10 rad/s, zeta = 0.1, wd = 9.94987
    assert "der(mass.v)    -100      -2" in done.stdout and "der(mass.s)       0       1" in done.stdout
    modes = [line.split() for line in done.stdout.split("eigenvalues:")[1].strip().split("\n")[1:]]
    assert modes == [["-1", "-", "9.94987j", "10", "0.1", "1.59155"],
                     ["-1", "+", "9.94987j", "10", "0.1", "1.59155"]]


def test_plot_file_from_result(mph, mph_subprocess, tmp_path):
    assert mph("simulate", RLC, "-o", "rlc.csv").returncode == 0
    done = mph_subprocess("plot", "rlc.csv", "c.v", "l.i", "--plot-file", "rlc.png")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "rlc.png").stat().st_size > 1000


def test_compile_writes_a_standalone_folder_that_runs(mph_subprocess, tmp_path):
    import subprocess
    import sys

    done = mph_subprocess("compile", RLC, "-o", "build")
    assert done.returncode == 0, done.stderr
    run = subprocess.run([sys.executable, "-I", str(tmp_path / "build" / "run.py")], capture_output=True,
                         text=True, timeout=120, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    columns = _csv(tmp_path / "build" / "result.csv")
    assert abs(columns["c.v"][-1] - 1.0) < 1e-2
    import json

    ir = json.loads((tmp_path / "build" / "model.ir.json").read_text())
    assert ir["type"] == "SolveIR" and ir["model"] == "RLC" and [u["name"] for u in ir["unknowns"]] == ["l.i", "c.v"]


def test_syntax_error_exits_1_with_a_located_message_and_no_traceback(mph):
    done = mph("check", ROOT / "tests" / "lang" / "errors" / "missing_semicolon.mph")
    assert done.returncode == 1
    assert "missing_semicolon.mph:2:" in done.stderr and "error[EP" in done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize("args", [("check", "no_such_file.mph"), ("simulate", str(RLC), "-p", "r.X=1"),
                                  ("simulate", str(RLC), "-p", "oops")])
def test_usage_errors_exit_2(mph, args):
    done = mph(*args)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "Traceback" not in done.stderr


def test_unknown_parameter_suggests_the_closest_name(mph):
    done = mph("simulate", RLC, "-p", "r.r=1")
    assert "did you mean `r.R`" in done.stderr


def test_second_run_uses_the_cache(mph, tmp_path, monkeypatch):
    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path / "fresh-cache"))  # the first run must compile
    first = mph("simulate", RLC, "-o", "a.csv")
    second = mph("simulate", RLC, "-o", "b.csv")
    assert first.returncode == second.returncode == 0
    assert list((tmp_path / "fresh-cache").glob("*.py")), "the first run wrote no generated code"
    compile_seconds = float(second.stdout.split("compile ")[1].split(" s")[0])
    assert compile_seconds < 0.5


COMMANDS = ["check", "flatten", "simulate", "plot", "linearize", "compile", "sweep", "optimize", "repl"]


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help_with_examples(mph, command):
    done = mph(command, "--help")
    assert done.returncode == 0
    assert f"usage: mph {command}" in done.stdout and "examples:" in done.stdout
    assert f"mph {command}" in done.stdout.split("examples:")[1]


def test_top_level_help_lists_every_command_and_no_command_is_a_usage_error(mph):
    done = mph("--help")
    assert all(command in done.stdout for command in COMMANDS)
    assert mph().returncode == 2 and mph("frobnicate").returncode == 2


def test_flatten_json_is_one_json_document_with_the_documented_keys(mph):
    flat = json.loads(mph("flatten", RLC, "--format", "json").stdout)
    assert sorted(flat) == ["asserts", "delays", "description", "equations", "experiment", "functions",
                            "initial_equations", "name", "variables", "whens"]
    assert len(flat["equations"]) == 26 and flat["equations"][0]["origin"]["kind"] == "component"


def test_flatten_latex_is_an_align_environment(mph):
    done = mph("flatten", RLC, "--format", "latex")
    assert done.stdout.startswith("\\begin{align*}") and "\\dot{" in done.stdout


def test_wrong_model_name_exits_1_with_the_name(mph):
    done = mph("check", RLC, "-m", "NoSuchModel")
    assert done.returncode == 1
    assert "NoSuchModel" in done.stderr and "Traceback" not in done.stderr


def test_debug_shows_the_traceback(mph):
    done = mph("check", ROOT / "tests" / "lang" / "errors" / "missing_semicolon.mph", "--debug")
    assert done.returncode != 0 and "Traceback" in done.stderr


@pytest.mark.parametrize("args, message", [
    (("-p", "r.R=abc"), "-p r.R: `abc` is not a number"),
    (("-p", "r.R="), "-p must look like NAME=VALUE"),
    (("--input", "u=missing.csv"), "no such file: missing.csv"),
    (("-o", "out.txt"), "must end with .csv or .mat"),
    (("--solver", "euler"), "invalid choice"),
])
def test_simulate_usage_errors_exit_2_with_the_reason(mph, args, message):
    done = mph("simulate", IO, *args)
    assert done.returncode == 2, done.stdout + done.stderr
    assert message in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("table, message", [
    ("0,1,2\n1,1,2\n", "must have two columns"),
    ("0,zero\n1,one\n", "is not a CSV of numbers"),
    ("1,0\n0,1\n", "must not decrease"),
])
def test_bad_input_tables_exit_2(mph, tmp_path, table, message):
    (tmp_path / "u.csv").write_text(table)
    done = mph("simulate", IO, "--input", "u=u.csv")
    assert done.returncode == 2 and message in done.stderr, done.stderr


def test_input_table_with_a_header_line(mph, tmp_path):
    (tmp_path / "u.csv").write_text("time,u\n0,1\n2,1\n")
    assert mph("simulate", IO, "--input", "u=u.csv", "-o", "out.csv").returncode == 0
    columns = _csv(tmp_path / "out.csv")
    np.testing.assert_allclose(columns["x"], 1 - np.exp(-columns["time"] / 0.5), atol=1e-5)


def test_unknown_input_name_exits_2(mph):
    done = mph("simulate", IO, "--input", "v=1")
    assert done.returncode == 2 and "no input `v`" in done.stderr


def test_failing_simulation_exits_1_and_keeps_the_results(mph, tmp_path):
    done = mph("simulate", HERE / "models" / "Blowup.mph", "-o", "out.csv")
    assert done.returncode == 1
    assert done.stdout.startswith("failed: t = 0 .. 0.99") and "error[ER002]" in done.stderr
    columns = _csv(tmp_path / "out.csv")
    t, x = columns["time"], columns["x"]
    assert 0.98 <= t[-1] < 1.0  # rows up to the failure, none after
    # x = 1/(1 - t); with rtol 1e-6 per step, errors grow like 1/(1 - t) towards the pole
    np.testing.assert_allclose(x, 1 / (1 - t), rtol=2e-3)


def test_unknown_plot_variable_exits_2_after_writing_the_results(mph, tmp_path):
    done = mph("simulate", RLC, "-o", "rlc.csv", "--plot", "c.x")
    assert done.returncode == 2
    assert "no variable `c.x` in the result; did you mean `c.v`?" in done.stderr
    assert "c.v" in _csv(tmp_path / "rlc.csv")


def test_summary_line_counts_steps_rejections_events_and_seconds(mph):
    done = mph("simulate", ROOT / "models" / "events" / "BouncingBall.mph", "-o", "ball.csv")
    assert done.returncode == 0, done.stderr
    words = done.stdout.split()
    assert words[0] == "success:" and "steps" in words and "rejected)," in words
    events = int(words[words.index("events") - 1])
    assert events >= 5  # the ball bounces several times
    assert "state," in words and "time)," in words
    assert "compile" in words and "simulate" in words


def test_plot_errors_exit_2(mph, tmp_path):
    assert mph("plot", "missing.csv", "x").returncode == 2
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    done = mph("plot", "bad.csv", "b")
    assert done.returncode == 2 and "not a result file" in done.stderr
    assert mph("simulate", IO, "-o", "io.csv").returncode == 0
    done = mph("plot", "io.csv", "nope")
    assert done.returncode == 2 and "no variable `nope`" in done.stderr


def test_mat_result_reads_the_same_in_dymat_and_loadmat_as_the_csv(mph, tmp_path):
    from mphlang.runtime.result import read_mat

    args = ("simulate", RLC, "--stop", "0.005", "-p", "r.R=20")
    assert mph(*args, "-o", "rlc.csv").returncode == 0
    assert mph(*args, "-o", "rlc.mat").returncode == 0
    csv = _csv(tmp_path / "rlc.csv")
    mat = scipy.io.loadmat(tmp_path / "rlc.mat", chars_as_strings=False)
    names = ["".join(column).rstrip() for column in mat["name"].T]
    data_2 = mat["data_2"]
    info = mat["dataInfo"]
    for name in ("c.v", "l.i", "r.v"):
        i = names.index(name)
        assert info[0, i] == 2
        np.testing.assert_array_equal(data_2[abs(info[1, i]) - 1] * np.sign(info[1, i]), csv[name])
    np.testing.assert_array_equal(data_2[0], csv["time"])
    assert read_mat(tmp_path / "rlc.mat")["r.R"][0] == 20.0
    DyMat = pytest.importorskip("DyMat")
    result = DyMat.DyMatFile(str(tmp_path / "rlc.mat"))
    np.testing.assert_array_equal(result.abscissa("c.v", valuesOnly=True), csv["time"])
    for name in ("c.v", "l.i"):
        np.testing.assert_array_equal(result.data(name), csv[name])
    assert float(np.ravel(result.data("r.R"))[0]) == 20.0


def test_simulate_plot_file_writes_a_png(mph, tmp_path):
    done = mph("simulate", RLC, "-o", "rlc.csv", "--plot", "c.v", "l.i", "--plot-file", "rlc.png")
    assert done.returncode == 0, done.stderr
    assert "plot written to rlc.png" in done.stdout
    assert (tmp_path / "rlc.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_simulate_plot_without_display_writes_the_default_png(mph, tmp_path):
    done = mph("simulate", RLC, "--plot", "c.v")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "RLC.png").stat().st_size > 1000 and (tmp_path / "RLC.csv").exists()


def test_plot_reads_mat_results(mph, tmp_path):
    assert mph("simulate", RLC, "-o", "rlc.mat").returncode == 0
    done = mph("plot", "rlc.mat", "c.v", "--plot-file", "from_mat.png")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "from_mat.png").stat().st_size > 1000


def test_compile_into_a_file_is_a_usage_error(mph, tmp_path):
    (tmp_path / "taken").write_text("")
    done = mph("compile", RLC, "-o", "taken")
    assert done.returncode == 2 and "exists and is not a folder" in done.stderr


def test_compile_errors_are_located(mph):
    done = mph("compile", ROOT / "tests" / "lang" / "errors" / "missing_semicolon.mph", "-o", "build")
    assert done.returncode == 1 and "missing_semicolon.mph:2:" in done.stderr


def test_repl_command_runs_a_piped_session(mph_subprocess):
    done = mph_subprocess("repl", IO, stdin="set T 0.25\nsimulate\nvalue x 0.5\n")
    assert done.returncode == 0, done.stdout + done.stderr
    value = float(done.stdout.split("x(0.5) = ")[1].split()[0])
    assert abs(value - (1 - np.exp(-0.5 / 0.25))) < 1e-5 or abs(value) < 1e-9  # u defaults to 0


def test_readme_generated_sections_match_a_fresh_run():
    """README.md's transcripts and tables are what the commands print now (seconds blanked)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_readme", ROOT / "scripts" / "make_readme_transcript.py")
    make_readme = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_readme)
    readme = (ROOT / "README.md").read_text()
    fresh = make_readme.replace_sections(readme, make_readme.sections())
    assert make_readme.normalise(fresh) == make_readme.normalise(readme), \
        "README.md is out of date: run python scripts/make_readme_transcript.py"
    assert readme.count("<!-- BEGIN generated:") == 5
    setup = readme.split("## Set up")[1].split("## Quick start")[0]
    assert [line for line in setup.splitlines() if line.startswith("pip install")] == [
        "pip install -e . && mph simulate models/electrical/RLC.mph",
        'pip install -e ".[test]" && python3 -m pytest']
