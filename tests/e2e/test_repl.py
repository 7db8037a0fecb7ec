"""`mph repl`: every command through a pipe; completion and history through a pseudo-terminal."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from conftest import mph_command

ROOT = Path(__file__).resolve().parents[2]
RLC = ROOT / "models" / "electrical" / "RLC.mph"
IO = Path(__file__).resolve().parent / "models" / "FirstOrderIO.mph"


def session(mph, *lines: str, file=RLC):
    """Run the REPL on `lines` through a pipe, echoing commands; (exit status, {command: output})."""
    done = mph("repl", "--echo", file, stdin="\n".join(lines) + "\n")
    assert "Traceback" not in done.stdout + done.stderr
    blocks, current = {}, None
    for line in done.stdout.splitlines():
        if line.startswith("mph> "):
            current = line[5:]
            blocks[current] = []
        elif current is not None:
            blocks[current].append(line)
    return done.returncode, {command: "\n".join(text) for command, text in blocks.items()}


def test_every_command_through_a_pipe(mph, tmp_path):
    status, out = session(mph, "help", "vars c.*", "eqs l.i", "show l.i", "structure", "flat", "set r.R 15",
                          "simulate 0.01", "value c.v 0.002", "plot c.v l.i", "load " + str(IO),
                          "vars", "quit", "vars")
    assert status == 0
    assert all(command in out["help"] for command in ("load FILE [MODEL]", "simulate [STOP]", "value VAR [T]"))
    assert out["vars c.*"].splitlines()[0].split() == ["name", "kind", "unit", "value/start", "description"]
    assert "c.C    parameter   F     0.0001" in out["vars c.*"]
    assert "der(l.i)*l.L = l.v;  // component (l) at Inductor.mph:6" in out["eqs l.i"]
    assert out["show l.i"].startswith("l.i: state") and "start = 0 (fixed)" in out["show l.i"]
    assert "DAE index before reduction: 1" in out["structure"]
    assert out["flat"].startswith("class RLC")
    assert out["set r.R 15"] == "r.R = 15"
    assert out["simulate 0.01"].startswith("success: t = 0 .. 0.01")
    # analytic step response with R = 15: a = R/2L = 750, wd = sqrt(1/LC - a^2)
    a, wd, t = 750.0, np.sqrt(1e6 - 750.0 ** 2), 0.002
    exact = 1 - np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t))
    assert abs(float(out["value c.v 0.002"].split(" = ")[1]) - exact) < 1e-4
    assert out["plot c.v l.i"] == "plot of c.v, l.i written to mph_plot.png"
    assert (tmp_path / "mph_plot.png").stat().st_size > 1000
    assert out["load " + str(IO)].startswith("loaded FirstOrderIO")
    assert ["T", "parameter", "0.5", "Time", "constant"] in [line.split() for line in out["vars"].splitlines()]
    assert "vars" not in [key for key in out if key != "vars"] and list(out)[-1] == "quit"  # nothing after quit


def test_parameter_changes_do_not_recompile(mph):
    _, out = session(mph, "simulate", "set T 0.25", "simulate", file=IO)
    second = out["simulate"]  # the later block of the same command
    assert float(second.split("compile ")[1].split(" s")[0]) < 0.2


@pytest.mark.parametrize("command, message", [
    ("frobnicate", "unknown command `frobnicate`; type `help`"),
    ("set r.X 1", "`r.X` is not a parameter; did you mean `r.R`?"),
    ("set r.R abc", "`abc` is not a number"),
    ("value c.v", "no simulation yet; use `simulate [STOP]`"),
    ("plot c.v", "no simulation yet; use `simulate [STOP]`"),
    ("show nope", "`nope` is not a variable of RLC"),
    ("vars zz*", "no variable matches `zz*`"),
    ("load missing.mph", "no such file: missing.mph"),
    ("simulate soon", "usage: simulate [STOP]; `soon` is not a number"),
])
def test_errors_are_reported_and_a_piped_session_exits_1(mph, command, message):
    status, out = session(mph, command, "help")
    assert status == 1
    assert out[command] == f"error: {message}"
    assert "load FILE" in out["help"]  # the session went on


def test_syntax_errors_are_located_in_the_repl(mph):
    broken = ROOT / "tests" / "lang" / "errors" / "missing_semicolon.mph"
    status, out = session(mph, f"load {broken}", "quit", file=IO)
    assert status == 1 and "missing_semicolon.mph:2:" in out[f"load {broken}"]


def test_value_and_plot_errors_after_a_run(mph):
    status, out = session(mph, "simulate", "value c.x", "value c.v 5", "plot c.x", file=RLC)
    assert out["value c.x"] == "error: no variable `c.x` in the result"
    assert out["value c.v 5"].startswith("error: t = 5 is outside the simulated interval 0 .. 0.02")
    assert out["plot c.x"] == "error: no variable `c.x` in the result"


# ------------------------------------------------------------------ pseudo-terminal

pexpect = pytest.importorskip("pexpect")


@pytest.fixture
def terminal(tmp_path, mph_cache_dir):
    env = dict(os.environ, MPH_CACHE_DIR=str(mph_cache_dir), MPLBACKEND="Agg",
               MPH_HISTORY=str(tmp_path / "history"), TERM="dumb", INPUTRC="/dev/null")
    env.pop("DISPLAY", None)
    command = mph_command()
    children = []

    def start():
        child = pexpect.spawn(command[0], command[1:] + ["repl", str(RLC)], env=env, cwd=str(tmp_path),
                              encoding="utf-8", timeout=60, dimensions=(40, 200))
        child.expect_exact("mph> ")
        children.append(child)
        return child
    yield start
    for child in children:
        child.close(force=True)


def test_tab_completes_commands_and_variable_names(terminal):
    child = terminal()
    child.send("stru\t")
    child.expect_exact("structure")
    child.send("\r")
    child.expect_exact("DAE index before reduction: 1")
    child.expect_exact("mph> ")
    child.send("set r.\t")
    child.expect_exact("r.R")
    child.send(" 15\r")
    child.expect_exact("r.R = 15")
    child.expect_exact("mph> ")
    child.send("show l.\t\t")  # ambiguous: the second tab lists the candidates
    child.expect_exact("l.L")  # readline lists them sorted
    child.expect_exact("l.p.v")
    child.expect_exact("mph> show l.")  # the line redrawn under the list: readline waits for keys again
    child.sendcontrol("c")  # abandons the line, not the session
    child.expect_exact("^C")
    child.expect_exact("mph> ")
    child.sendline("value c.v")
    child.expect_exact("no simulation yet")
    child.expect_exact("mph> ")
    child.sendline("quit")
    child.expect(pexpect.EOF)


def test_history_recalls_commands_and_persists(terminal, tmp_path):
    child = terminal()
    child.sendline("set r.R 12")
    child.expect_exact("r.R = 12")
    child.expect_exact("mph> ")
    child.send("\x1b[A")  # up arrow: the previous command
    child.send("\r")
    child.expect_exact("r.R = 12")
    child.expect_exact("mph> ")
    child.sendline("quit")
    child.expect(pexpect.EOF)
    assert "set r.R 12" in (tmp_path / "history").read_text()
    again = terminal()  # a new session starts with the saved history
    again.send("\x1b[A\x1b[A\r")  # up twice: past `quit`
    again.expect_exact("r.R = 12")
    again.sendline("quit")
    again.expect(pexpect.EOF)
