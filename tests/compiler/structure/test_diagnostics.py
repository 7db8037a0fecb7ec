"""Singular models: each file in diagnostics/ marks its offending lines with `// expect-error ESnnn`.

The runner analyses the file (against the standard library) and requires the
set of (code, line) of the errors located in that file to equal the marked
set; further tests check that the messages name the problem in the user's terms.
"""

from __future__ import annotations

from pathlib import Path

import expect_errors
import pytest

import mphlang
from mphlang.lang.diagnostics import CompileError

HERE = Path(__file__).parent / "diagnostics"
FILES = sorted(HERE.glob("*.mph"))


def expected_errors(path: Path) -> set[tuple[str, int]]:
    """(code, line) of every `// expect-error ESnnn` marker in `path`."""
    return expect_errors.expected_errors(path, r"ES\d{3}")


def reported(path: Path) -> tuple[set[tuple[str, int]], str]:
    """(code, line) of the errors located in `path`, and the rendered diagnostics."""
    return expect_errors.located_errors(lambda p: mphlang.load(p).structured, path)


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_expected_errors_are_reported(path):
    expected = expected_errors(path)
    assert expected, f"{path.name} marks no expected error"
    found, rendered = reported(path)
    assert found == expected, rendered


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


def _balance_error(tmp_path, text: str) -> str:
    path = tmp_path / "Unbalanced.mph"
    path.write_text(text)
    with pytest.raises(CompileError) as info:
        assert mphlang.load(path).flat is None
    return str(info.value)


def test_too_few_equations_names_the_variable_no_equation_determines(tmp_path):
    """`z - z` cancels, so z is in no equation: the count alone would not say which is free."""
    rendered = _balance_error(tmp_path, """model Under
  Real x(start = 1, fixed = true);
  Real y;
  Real z;
equation
  der(x) = -x + y;
  y = 2*x + z - z;
end Under;
""")
    assert "error[EF009]: the model `Under` has 2 equations for 3 unknowns (too few equations)" in rendered
    assert "note: no equation determines `z`\n" in rendered
    assert "Unbalanced.mph:4:8: note: `z` is declared here" in rendered


def test_too_many_equations_names_the_equations_in_excess(tmp_path):
    rendered = _balance_error(tmp_path, """model Over
  Real x(start = 1, fixed = true);
  Real y;
equation
  der(x) = -x + y;
  y = 2*x;
  y = 3*time;
end Over;
""")
    assert "these 3 equations determine only 2 variables (`x`, `y`): one of them is in excess" in rendered
    for line, text in ((5, "der(x) = y - x"), (6, "y = 2*x"), (7, "y = 3*time")):
        assert f"Unbalanced.mph:{line}:3: note: {text}" in rendered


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
