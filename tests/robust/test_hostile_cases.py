"""The 14 cases of issue 18 (hostile and clumsy input), each with the message it must now get.

Every case once ended in a Python exception, a crash, a silent NaN or an ignored setting. Each
test writes the minimal model into `tmp_path` and checks the answer in-process (`mphlang.load`,
or `cli.main` for command-line behaviour); the one subprocess test is Ctrl-C (case 11).
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import mphlang
from mphlang import cli
from mphlang.lang import limits
from mphlang.lang.diagnostics import CompileError

ROOT = Path(__file__).resolve().parents[2]


def write(tmp_path: Path, text: str, name: str = "M.mph") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def compile_error(path: Path, model: str | None = None) -> str:
    """The rendered CompileError of checking `path` (the test fails when there is none)."""
    with pytest.raises(CompileError) as caught:
        mphlang.load(path, model).check()
    return str(caught.value)


def located(message: str, path: Path, code: str, line: int) -> bool:
    return f"{path}:{line}:" in message and f"error[{code}]" in message


def refused(tmp_path: Path, text: str, code: str, line: int, model: str | None = None) -> str:
    """The rendered CompileError of checking `text` as a file, asserted to be `code` at `line`."""
    path = write(tmp_path, text)
    message = compile_error(path, model)
    assert located(message, path, code, line), message
    return message


# ---------------------------------------------------------------- 1, 2, 7: values that are no numbers


def test_01_parameter_sqrt_of_minus_one(tmp_path):
    message = refused(tmp_path, "model M\n  parameter Real p = sqrt(-1);\n  Real x(start = 1, fixed = true);\n"
                      "equation\n  der(x) = -p*x;\nend M;\n", "EF101", 2)
    assert "`sqrt(-1)` is not a real number" in message


def test_01_parameter_sqrt_of_a_negative_parameter(tmp_path):
    message = refused(tmp_path, "model M\n  parameter Real q = -1;\n  parameter Real p = sqrt(q);\n"
                      "  Real x(start = 1, fixed = true);\nequation\n  der(x) = -p*x;\nend M;\n", "EI005", 3)
    assert "the value of `p` is not a real number" in message


def test_02_stop_time_log_of_zero(tmp_path):
    path = write(tmp_path, "model M\n  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;\n"
                           "  annotation(experiment(StopTime = log(0)));\nend M;\n")
    message = compile_error(path)
    assert located(message, path, "EI005", 5) or located(message, path, "EF011", 5)
    assert "log(0)" in message and "not a real number" in message


def test_07_ragged_array(tmp_path):
    message = refused(tmp_path, "model M\n  parameter Real a[2, 2] = {{1, 2}, {3}};\n  Real x = time;\nend M;\n",
                      "EF106", 2)
    assert "equal sizes" in message and "[2]" in message and "[1]" in message


def test_07_range_to_infinity(tmp_path):
    message = refused(tmp_path, "model M\n  Real x;\nequation\n  for i in 1:1e309 loop\n    x = time;\n"
                      "  end for;\nend M;\n", "EP019", 4)
    assert "the number `1e309` is too large" in message


def test_07_range_to_a_huge_bound(tmp_path):
    path = write(tmp_path, "model M\n  Real x;\nequation\n  for i in 1:10^300 loop\n    x = time;\n"
                           "  end for;\nend M;\n")
    message = compile_error(path)
    assert located(message, path, "EI012", 4) and "elements; the limit is 1,000,000" in message


def test_07_very_long_unknown_name(tmp_path):
    name = "a" * 300
    message = refused(tmp_path, f"model M\n  {name}.Thing t;\n  Real x = time;\nend M;\n", "EN001", 2)
    assert f"unknown name `{name}`" in message


def test_07_when_against_an_imaginary_number(tmp_path):
    message = refused(tmp_path, "model M\n  Real h = time;\n  discrete Real k(start = 0);\nequation\n"
                      "  when h < sqrt(-1) then\n    k = 1;\n  end when;\nend M;\n", "EF101", 5)
    assert "`sqrt(-1)` is not a real number" in message


# ---------------------------------------------------------------- 3: depth


def test_03_thousand_term_sum_compiles_and_simulates(tmp_path):
    terms = " + ".join(["y"] * 1000)
    path = write(tmp_path, f"model M\n  Real x;\n  Real y = time;\nequation\n  x = {terms};\n"
                           "  annotation(experiment(StopTime = 1));\nend M;\n")
    result = mphlang.load(path).simulate(points=3)
    assert result.status == "success"
    assert result["x"][-1] == pytest.approx(1000.0, rel=1e-12)  # x = 1000*y = 1000*time


def test_03_thousand_nested_parentheses(tmp_path):
    message = refused(tmp_path, "model M\n  Real x;\nequation\n  x = " + "(" * 1000 + "time" + ")" * 1000
                      + ";\nend M;\n", "EP018", 4)
    assert "nested too deeply" in message


def test_03_two_thousand_deep_extends_chain(tmp_path):
    classes = ["  model B0\n    Real x = time;\n  end B0;\n"]
    classes += [f"  model B{i}\n    extends B{i - 1};\n  end B{i};\n" for i in range(1, 2001)]
    path = write(tmp_path, "package P\n" + "".join(classes) + "end P;\n")
    message = compile_error(path, "P.B2000")
    assert "error[EI001]" in message and "classes deep" in message


# ---------------------------------------------------------------- 4, 5: sizes and containment


def test_04_billion_element_array(tmp_path):
    message = refused(tmp_path, "model M\n  Real arr[1000000000];\nend M;\n", "EI012", 2)
    assert "`arr` would have 1,000,000,000 elements; the limit is 1,000,000" in message


def test_04_model_containing_itself(tmp_path):
    message = refused(tmp_path, "model M\n  M m;\nend M;\n", "EI010", 2)
    assert "containment cycle: `M` contains `m` of class `M`" in message


def test_04_mutual_containment_names_the_chain(tmp_path):
    message = refused(tmp_path, "package P\n  model A\n    B b;\n  end A;\n  model B\n    A a;\n  end B;\n"
                      "  model Top\n    A a;\n  end Top;\nend P;\n", "EI010", 6, model="P.Top")
    assert "`P.A` contains `b` of class `P.B`, which contains `a` of class `P.A`" in message


def test_04_connector_containing_itself(tmp_path):
    refused(tmp_path, "connector C\n  Real v;\n  C c;\nend C;\n", "EI010", 3, model="C")


def test_05_hundred_million_iterations(tmp_path):
    message = refused(tmp_path, "model M\n  Real x;\nequation\n  for i in 1:100000000 loop\n    x = time;\n"
                      "  end for;\nend M;\n", "EI012", 4)
    assert "the range 1:100000000 has 100,000,000 elements" in message


def test_05_element_limit_is_configurable(tmp_path):
    path = write(tmp_path, "model M\n  Real a[20];\nequation\n  a = fill(time, 20);\nend M;\n")
    previous = limits.configure(elements=10)
    try:
        message = compile_error(path)
    finally:
        limits.restore(previous)
    assert "the limit is 10" in message
    assert mphlang.load(path).check()["unknowns"] == 20


# ---------------------------------------------------------------- 6: settings


@pytest.mark.parametrize("setting, message", [
    ("StopTime = -1", "the stop time -1 must be after the start time 0"),
    ("StartTime = 1, StopTime = 1", "the stop time 1 must be after the start time 1"),
    ("StopTime = 1, Interval = 0", "the output interval must be positive, not 0"),
    ("StopTime = 1e9, Interval = 1e-6", "the output grid would have 1,000,000,000,000,001 points"),
])
def test_06_experiment_settings_are_checked(tmp_path, setting, message):
    path = write(tmp_path, "model M\n  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;\n"
                           f"  annotation(experiment({setting}));\nend M;\n")
    rendered = compile_error(path)
    assert located(rendered, path, "EF011", 5) and message in rendered


@pytest.mark.parametrize("arguments, message", [
    (["--stop", "-1"], "the stop time -1 must be after the start time 0"),
    (["--interval", "0"], "the output interval must be positive"),
    (["--stop", "1e9", "--interval", "1e-6"], "at most 10,000,000 are kept"),
    (["--rtol", "0"], "the tolerance must be between 0 and 1"),
])
def test_06_command_line_settings_are_usage_errors(tmp_path, capsys, arguments, message):
    path = write(tmp_path, "model M\n  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;\nend M;\n")
    assert cli.main(["simulate", str(path), "-o", str(tmp_path / "out.csv"), *arguments]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out.csv").exists()


# ---------------------------------------------------------------- 8, 9: numerical faults


@pytest.fixture(scope="module")
def pole_result(tmp_path_factory):
    path = write(tmp_path_factory.mktemp("pole"), "model M\n  Real x(start = 0, fixed = true);\n  Real y;\n"
                 "equation\n  der(x) = 1;\n  y = 1/(x - 0.5);\n  annotation(experiment(StopTime = 1));\nend M;\n")
    return path, mphlang.load(path).simulate()


def test_08_pole_is_a_failure_at_its_time(pole_result):
    path, result = pole_result
    assert result.status == "failed"
    assert "error[ER005]: division by zero: `x - 0.5` passes through 0 in `y = 1/(x - 0.5)`" in result.message
    assert f"({path}:6:3)" in result.message
    assert result.t_reached == pytest.approx(0.5, abs=1e-9)  # der(x) = 1 from 0: x = 0.5 at t = 0.5


def test_08_results_end_at_the_last_good_point(pole_result):
    _, result = pole_result
    assert result.t[-1] < 0.5 and np.all(np.isfinite(result["y"]))
    assert np.allclose(result["y"], 1 / (result.t - 0.5), rtol=1e-6)  # the exact solution up to there


@pytest.mark.parametrize("function, equation, bound", [
    ("log", "y = log(x)", "log(u) needs u > 0, MLS §3.7.3"),
    ("sqrt", "y = sqrt(x)", "sqrt(v) needs v >= 0, MLS §3.7.1"),
    ("sqrt", "der(z) = -x^0.5", "sqrt(v) needs v >= 0, MLS §3.7.1"),
])
def test_08_09_domain_of_log_and_sqrt(tmp_path, function, equation, bound):
    unknown = "Real z(start = 0, fixed = true);" if "der(z)" in equation else "Real y;"
    path = write(tmp_path, f"model M\n  Real x(start = 1, fixed = true);\n  {unknown}\nequation\n"
                           f"  der(x) = -1;\n  {equation};\n  annotation(experiment(StopTime = 2));\nend M;\n")
    result = mphlang.load(path).simulate()
    assert result.status == "failed"
    assert "error[ER005]" in result.message and bound in result.message and f"`{equation}`" in result.message
    assert f"({path}:6:3)" in result.message
    # x = 1 - t leaves the domain at t = 1; the results keep everything before, all finite
    assert result.t_reached == pytest.approx(1.0, abs=1e-6)
    assert result.t[-1] <= 1.0 and all(np.all(np.isfinite(result[n])) for n in result.trajectory_names)


# ---------------------------------------------------------------- 10: structural parameters


def test_10_structural_parameter_recompiles(tmp_path):
    model = mphlang.load(ROOT / "models" / "mechanical" / "MassChain.mph")
    assert "N" in model.structural_parameters()
    result = model.simulate(stop=0.5, params={"N": 3, "F": 20.0})
    assert result.status == "success"
    masses = [n for n in result.trajectory_names if n.startswith("mass[") and n.endswith("].s")]
    assert len(masses) == 3 and result["N"][0] == 3 and result["F"][0] == 20.0
    again = model.simulate(stop=0.5, params={"N": 3})  # the variant is reused, not compiled again
    assert again.timings.get("codegen", 0.0) == 0.0 and len(again.trajectory_names) == len(result.trajectory_names)


def test_10_structural_parameter_in_an_array_element_is_refused(tmp_path):
    path = write(tmp_path, "model M\n  model C\n    parameter Integer n = 2;\n    Real v[n];\n  equation\n"
                           "    v = fill(time, n);\n  end C;\n  C c[2];\nend M;\n")
    model = mphlang.load(path)
    with pytest.raises(mphlang.ModelUsageError, match=r"`c\[1\].n` is a structural parameter"):
        model.simulate(stop=1, params={"c[1].n": 3})


# ---------------------------------------------------------------- 11: Ctrl-C


def test_11_interrupt_keeps_the_results_in_process(tmp_path):
    path = write(tmp_path, "model M\n  Real x(start = 1, fixed = true);\n  Real v(start = 0, fixed = true);\n"
                           "equation\n  der(x) = v;\n  der(v) = -x;\n"
                           "  annotation(experiment(StopTime = 5e4, Interval = 0.01));\nend M;\n")
    model = mphlang.load(path)
    assert model.system.n == 2  # compiled before the clock starts
    sent: dict = {}

    def interrupt():
        sent["cpu"] = time.process_time()
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(1.0, interrupt)
    timer.start()
    result = model.simulate()  # 5,000,001 output times: never allocated at once
    reacted = time.process_time() - sent["cpu"]
    timer.join()
    assert result.status == "interrupted" and result.message.startswith("interrupted at t=")
    assert reacted < 0.5  # CPU seconds from the signal to the result (wall time depends on the machine's load)
    assert len(result.t) > 10 and np.allclose(result["x"], np.cos(result.t), atol=1e-4)


def mph_script() -> list[str]:
    """The installed `mph` console script of this Python."""
    import shutil
    import sys

    script = Path(sys.executable).with_name("mph")
    return [str(script)] if script.exists() else [shutil.which("mph") or "mph"]


@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
def test_11_ctrl_c_writes_partial_results_and_exits_130(tmp_path):
    import subprocess

    write(tmp_path, "model M\n  Real x(start = 1, fixed = true);\n  Real v(start = 0, fixed = true);\n"
                    "equation\n  der(x) = v;\n  der(v) = -x;\n"
                    "  annotation(experiment(StopTime = 5e4, Interval = 0.01));\nend M;\n")
    env = dict(os.environ, MPH_CACHE_DIR=str(tmp_path / "cache"))
    started = time.monotonic()
    warm = subprocess.run(mph_script() + ["simulate", "M.mph", "--stop", "0.1", "-o", "warm.csv"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=300)
    assert warm.returncode == 0, warm.stderr
    start_up = time.monotonic() - started  # the same start-up again, then it simulates
    process = subprocess.Popen(mph_script() + ["simulate", "M.mph", "-o", "out.csv", "--no-progress"],
                               cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(max(3.0, 2 * start_up))
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert out.startswith("interrupted: t = 0 .. ") and "interrupted at t=" in err
    rows = (tmp_path / "out.csv").read_text().splitlines()
    assert rows[0].startswith("time,") and rows[-1].startswith("# interrupted at t=")
    assert len(rows) > 3 and math.isfinite(float(rows[-2].split(",")[0]))


# ---------------------------------------------------------------- 12, 13, 14


def test_12_control_characters_are_escaped(tmp_path, capsys):
    path = write(tmp_path, 'model M "desc"\n  Real x = time +* 1; // evil \x1b[2J\x1b[31m red\nend M;\n')
    assert cli.main(["check", str(path)]) == 1
    err = capsys.readouterr().err
    assert "\x1b" not in err and "// evil \\x1b[2J\\x1b[31m red" in err
    assert err.splitlines()[2].index("^") == err.splitlines()[1].index("*")  # the caret still points at `*`


def test_13_circular_extends_is_reported_without_choosing_a_model(tmp_path):
    path = write(tmp_path, "model A\n  extends B;\nend A;\nmodel B\n  extends A;\nend B;\n")
    message = compile_error(path)
    assert located(message, path, "EI001", 1) and "extends cycle: A -> B -> A" in message


def test_14_output_to_dev_null_and_standard_output(tmp_path, capsys):
    path = write(tmp_path, "model M\n  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;\nend M;\n")
    assert cli.main(["simulate", str(path), "-o", os.devnull, "--stop", "0.5"]) == 0
    assert capsys.readouterr().out.startswith("success: ")
    assert cli.main(["simulate", str(path), "-o", "-", "--stop", "1", "--points", "3"]) == 0
    captured = capsys.readouterr()
    rows = captured.out.splitlines()
    assert rows[0] == "time,x" and len(rows) == 4 and float(rows[-1].split(",")[1]) == pytest.approx(math.exp(-1), rel=1e-5)
    assert captured.err.startswith("success: ") and "-> standard output" in captured.err


# ---------------------------------------------------------------- finds of the 10^5 fuzz run


def test_sample_with_one_argument_is_located(tmp_path):
    message = refused(tmp_path, "model M\n  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;\n"
                      "  when sample(x) then\n  end when;\nend M;\n", "EF101", 5)
    assert "`sample` takes 2 argument(s), got 1" in message


@pytest.mark.parametrize("declarations, code, line", [
    ("  parameter Real f = mod(1, 1e-320);\n", "EF101", 2),
    ("  parameter Real a = 1e-320;\n  parameter Real f = mod(1, a);\n", "EI005", 3),
])
def test_floor_of_an_infinite_value_is_located_not_a_crash(tmp_path, declarations, code, line):
    """symengine's floor of an infinite Float raises SIGFPE: mod(1, 1e-320) ended the process."""
    message = refused(tmp_path, f"model M\n{declarations}  Real x = f*time;\nend M;\n", code, line)
    assert "not a finite number" in message or "floor or ceil of an infinite value" in message


def test_state_events_before_time_zero(tmp_path):
    """A bouncing ball started at t = -1: the event point was pushed past zero by a negative ulp
    (np.spacing < 0 below 0), walked backwards, and a solver was asked to run from -0.75 to -1.55."""
    path = write(tmp_path, "model M\n  Real h(start = 1, fixed = true);\n  Real v(start = 0, fixed = true);\n"
                           "equation\n  der(h) = v;\n  der(v) = -9.81;\n  when h < 0 then\n    reinit(v, -0.8*pre(v));\n"
                           "  end when;\n  annotation(experiment(StartTime = -1, StopTime = 0.5));\nend M;\n")
    result = mphlang.load(path).simulate()
    assert result.status == "success", result.message
    first = -1 + math.sqrt(2 / 9.81)  # h = 1 - g (t + 1)^2 / 2 reaches 0
    assert result.events[0][0] == pytest.approx(first, abs=1e-6)


# ---------------------------------------------------------------- finds of the seed-22 fuzz run


@pytest.mark.parametrize("kappa", ["0", "-0"])
def test_a_start_value_dividing_by_a_zero_parameter_is_no_crash(tmp_path, kappa):
    """`start = p^(1/kappa)` with kappa = -0 raised ZeroDivisionError while the system was built."""
    path = write(tmp_path, f"model M\n  parameter Real kappa = {kappa};\n  parameter Real p = 2;\n"
                           "  Real x(start = p^(1/kappa));\nequation\n  der(x) = -x;\n"
                           "  annotation(experiment(StopTime = 1));\nend M;\n")
    result = mphlang.load(path).simulate()
    assert result.status in ("success", "failed") and result.message is not None
    if result.status == "success":  # the start value is a guess: x starts at its default 0
        np.testing.assert_allclose(result["x"], 0.0, atol=1e-12)


@pytest.mark.parametrize("declaration", ["Real a[a];", "parameter Boolean b = true; Real c if c > 0;"])
def test_a_declaration_that_needs_itself_is_located(tmp_path, declaration):
    """`Real a[a]` (seed-23 fuzz run) recursed until Python's stack limit."""
    message = refused(tmp_path, f"model M\n  {declaration}\nend M;\n", "EI006", 2)
    assert "depends on" in message and "itself" in message
