"""Structural diagnostics from the command line: each file in diagnostics/ marks its offending
lines with `// expect-error CODE` or `// expect-warning CODE` (`// expect-no-diagnostics` for a
model that must pass cleanly).

The runner runs `mph check FILE` (against the standard library) and requires the set of
(code, line) of the errors, and of the warnings, printed for that file to equal the marked
sets, and the exit status to say whether there was an error; further tests check that the
messages name the problem in the user's terms.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import expect_errors
import pytest

import mphlang
from mphlang.lang.diagnostics import CompileError

HERE = Path(__file__).parent / "diagnostics"
FILES = sorted(HERE.glob("*.mph"))
CODES = r"E[SF]\d{3}"


def reported(path: Path) -> tuple[set[tuple[str, int]], str]:
    """(code, line) of the errors located in `path`, and the rendered diagnostics (the API)."""
    return expect_errors.located_errors(lambda p: mphlang.load(p).structured, path)


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_mph_check_prints_the_marked_errors_and_warnings(mph, caplog, path):
    errors = expect_errors.expected_errors(path, CODES)
    warnings = expect_errors.expected_errors(path, CODES, kind="warning")
    clean = re.search(r"//\s*expect-no-diagnostics", path.read_text()) is not None
    assert errors or warnings or clean, f"{path.name} marks nothing to expect"
    with caplog.at_level(logging.WARNING):
        done = mph("check", str(path))
    # a process prints warnings through logging's last-resort handler; pytest's handler takes them here
    printed = done.stderr + "".join(record.getMessage() + "\n" for record in caplog.records)
    assert "Traceback" not in printed
    assert expect_errors.printed_diagnostics(printed, path) == errors, printed
    assert expect_errors.printed_diagnostics(printed, path, kind="warning") == warnings, printed
    assert done.returncode == (1 if errors else 0), printed
    if clean:
        assert printed == "" and "states" in done.stdout, printed


def test_missing_ground_is_named_as_such_with_the_circuit_components():
    _, rendered = reported(HERE / "no_ground.mph")
    assert "the circuit of c, r, source has no ground: potentials are undetermined" in rendered
    assert "Electrical.Ground" in rendered


def test_open_connector_names_the_connector_and_its_zero_flow():
    _, rendered = reported(HERE / "open_connector.mph")
    assert "the connector `source.n` is not connected" in rendered
    assert "source.n.i = 0" in rendered
    assert "undetermined: `source.n.v` of source" in rendered


def test_structurally_singular_model_lists_the_equations_and_the_free_variable():
    _, rendered = reported(HERE / "underdetermined.mph")
    assert "these 3 equations determine only 2 variables (`x`, `y`)" in rendered
    assert "y = 2*x" in rendered and "(x + y)^2 = 9" in rendered
    assert "no equation is left to determine `z`" in rendered


def test_inconsistent_initial_problem_names_the_initial_equation_and_the_fixed_state():
    _, rendered = reported(HERE / "inconsistent_init.mph")
    assert "inconsistent initial conditions for x: x = 2 [initial (top level)] and x = 1 (start, fixed = true) " \
           "cannot both hold" in rendered
    assert "x = 1 (start, fixed = true) is off by 1 where the others hold" in rendered


def test_start_values_off_the_pendulum_circle_are_inconsistent_through_the_constraint():
    _, rendered = reported(HERE / "inconsistent_pendulum.mph")
    assert "x = 0.6 (start, fixed = true) and y = -0.7 (start, fixed = true) cannot both hold" in rendered
    assert "through the model equation x^2 + y^2 = L^2" in rendered
    # y = -sqrt(1 - 0.36) = -0.8 on the circle, where the others hold
    assert "y = -0.7 (start, fixed = true) is off by -0.1 where the others hold" in rendered


def test_a_grounded_circuit_and_a_free_mechanical_chain_pass_the_reference_check():
    """No false alarm: RLC is grounded; a mass chain's flange positions are tied to states."""
    root = Path(__file__).parents[3] / "models"
    for model in ("electrical/RLC.mph", "mechanical/MassChain.mph", "mechanical/FourBar.mph"):
        assert mphlang.load(root / model).structured.index >= 1


def test_free_masses_without_a_wall_are_no_missing_reference(tmp_path):
    """Positions of free masses are states (fixed by their start values), not undetermined potentials."""
    path = tmp_path / "FreeMasses.mph"
    path.write_text("""model FreeMasses
  Translational.Mass m1(m = 1, s(start = 0, fixed = true), v(start = 1, fixed = true));
  Translational.Mass m2(m = 1, s(start = 1, fixed = true), v(start = 0, fixed = true));
  Translational.Spring k(c = 10);
equation
  connect(m1.flange_b, k.flange_a);
  connect(k.flange_b, m2.flange_a);
end FreeMasses;
""")
    assert len(mphlang.load(path).structured.layout.states) == 4


def test_too_few_equations_names_the_variable_no_equation_determines(mph):
    """`z - z` cancels, so z is in no equation: the count alone would not say which is free."""
    printed = mph("check", str(HERE / "too_few_equations.mph")).stderr
    assert "error[EF009]: the model `TooFewEquations` has 2 equations for 3 unknowns (too few equations)" in printed
    assert "note: no equation determines `z`\n" in printed
    assert "too_few_equations.mph:6:8: note: `z` is declared here" in printed


def test_too_many_equations_names_the_equations_in_excess(mph):
    printed = mph("check", str(HERE / "too_many_equations.mph")).stderr
    assert "these 3 equations determine only 2 variables (`x`, `y`): one of them is in excess" in printed
    for line, text in ((6, "der(x) = y - x"), (7, "y = 2*x"), (8, "y = 3*time")):
        assert f"too_many_equations.mph:{line}:3: note: {text}" in printed


def test_redundant_initial_conditions_are_named_in_the_warning(mph, caplog):
    with caplog.at_level(logging.WARNING):
        assert mph("check", str(HERE / "redundant_pendulum.mph")).returncode == 0
    assert "warning[ES021]: redundant initial conditions left out: y = -0.8 (start, fixed = true) and 1 more" \
        in caplog.text
    assert "redundant_pendulum.mph:9:8: note: also left out: vy = 0 (start, fixed = true)" in caplog.text


def test_tank_levels_set_by_an_initial_equation_and_a_start_value(mph):
    done = mph("check", str(HERE / "tank_levels.mph"))
    assert "states (2): t1.port.p, t2.port.p" in done.stdout
    assert "  initial equations: t1.port.p = 200000.0\n" in done.stdout, done.stdout
    assert "fixed to their start values (under-determined otherwise): t2.port.p\n" in done.stdout


TANK = """model Tanks "Two tanks whose port pressures are the states, joined by a restriction"
  model Tank
    parameter Real C = 1e-9 "Hydraulic capacitance";
    Hydraulic.Port port;
  equation
    C*{law} = port.q;
  end Tank;
  Tank t1(port(p(start = 2e5)));
  Tank t2(port(p(start = 1e5)));
  Hydraulic.LaminarResistance r(R = 1e9);
equation
  connect(t1.port, r.port_a);
  connect(r.port_b, t2.port);
end Tanks;
"""


def test_pressures_that_are_states_set_their_own_level(tmp_path):
    """Only pressure differences drive the flow, but each tank pressure is a state: its initial
    value (here the start value) fixes the level, so ES004 must not fire. Total volume is
    conserved: C*p1 + C*p2 stays 3e5*C, and both settle at 1.5e5."""
    path = tmp_path / "Tanks.mph"
    path.write_text(TANK.format(law="der(port.p)"))
    model = mphlang.load(path)
    assert sorted(s.name for s in model.structured.layout.states) == ["t1.port.p", "t2.port.p"]
    result = model.simulate(stop=10.0)
    assert result["t1.port.p"][-1] == pytest.approx(1.5e5, rel=1e-4)
    assert result["t1.port.p"] + result["t2.port.p"] == pytest.approx(3e5, rel=1e-6)


def test_a_level_that_only_moves_as_a_difference_still_has_no_reference(tmp_path):
    """A capacitor written with `der(p.v) - der(n.v)` and a resistor, no ground: the shift of
    both potentials by any c(t) leaves every equation unchanged, so ES004 still fires."""
    path = tmp_path / "Floating.mph"
    path.write_text("""model Floating
  model Cap
    Electrical.Pin p;
    Electrical.Pin n;
    parameter Real C = 1;
  equation
    C*(der(p.v) - der(n.v)) = p.i;
    p.i + n.i = 0;
  end Cap;
  Cap c;
  Electrical.Resistor r(R = 1);
equation
  connect(r.p, c.p);
  connect(r.n, c.n);
end Floating;
""")
    with pytest.raises(CompileError) as info:
        assert mphlang.load(path).structured is None
    assert "error[ES004]: the circuit of c, r has no ground" in str(info.value)
