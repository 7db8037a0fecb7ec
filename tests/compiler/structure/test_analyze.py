"""The structure stage end to end on hand-built flat models."""

from __future__ import annotations

import pytest

from flat_models import D, V, cartesian_pendulum, flat_model, series_rlc

from mphlang.compiler.structure.analyze import analyze
from mphlang.lang.diagnostics import CompileError


def test_series_rlc_is_index_one_with_capacitor_voltage_and_inductor_current_as_states():
    structured = analyze(series_rlc())
    assert structured.index == 1
    assert [s.name for s in structured.layout.states] == ["l.i", "c.v"]
    assert structured.differentiated == ()
    assert "r.i" in structured.aliases


def test_cartesian_pendulum_is_index_three_with_two_states():
    structured = analyze(cartesian_pendulum())
    assert structured.index == 3
    assert len(structured.layout.states) == 2
    constraint = V("x") ** 2 + V("y") ** 2 - V("L") ** 2
    times = [d.times for d in structured.differentiated if d.equation.residual == constraint]
    assert times == [2]
    # the constraint is kept, differentiated once and twice
    assert len(structured.equations) == 5 + 2 + 2  # + two velocity equations differentiated once


def test_two_capacitors_in_parallel_give_index_two_and_one_state_less():
    v1, v2, i1, i2 = V("c1.v"), V("c2.v"), V("c1.i"), V("c2.i")
    flat = flat_model("CapLoop", [("c1.v", 0, None), ("c2.v", 0, None), ("c1.i", None, None),
                                  ("c2.i", None, None), ("i", None, None)],
                      [("C1", 1e-3), ("C2", 2e-3), ("R", 10.0), ("V0", 1.0)],
                      [V("C1") * D(v1) - i1, V("C2") * D(v2) - i2, v1 - v2,
                       V("i") - i1 - i2, V("V0") - V("R") * V("i") - v1])
    structured = analyze(flat)
    assert structured.index == 2
    assert len(structured.layout.states) == 1


def test_underdetermined_model_names_the_free_variables():
    flat = flat_model("Under", [("a", None, None), ("b", None, None)], [], [V("a") * V("b") - 1])
    with pytest.raises(CompileError) as info:
        analyze(flat)
    text = str(info.value)
    assert "ES006" in text and "(1 equations for 2 variables)" in text
    assert "`a`" in text and "`b`" in text


def test_differentiating_a_time_dependent_constraint_keeps_the_time_derivative():
    """A capacitor forced by v = V sin(w t): index reduction gives i = C V w cos(w t), not 0."""
    import symengine as se

    from mphlang.compiler import symbolic

    v, i, s = V("c.v"), V("c.i"), V("src.v")
    t = symbolic.TIME
    flat = flat_model("Forced", [("c.v", None, None), ("c.i", None, None), ("src.v", None, None)],
                      [("C", 2.0), ("Vamp", 3.0), ("w", 5.0)],
                      [s - V("Vamp") * se.sin(V("w") * t), v - s * 1.0 - 0 * i, V("C") * D(v) - i])
    structured = analyze(flat)
    assert structured.index == 2
    derivative = [eq.residual for eq in structured.equations if "der(" in str(eq.residual)
                  and "cos" in str(eq.residual)]
    assert derivative, [str(eq.residual) for eq in structured.equations]


def test_regularity_check_of_the_reduced_equations_lists_the_singular_parts():
    """The report on the alias-reduced equations (when the flat ones look regular) on
    x = 1, y = 2*x, (x + y)^2 = 9 in x, y, z."""
    from mphlang.compiler.structure import reassemble
    from mphlang.compiler.structure.alias import eliminate_aliases
    from mphlang.compiler.structure.analyze import _reduced_singular_error

    x, y = V("x"), V("y")
    flat = flat_model("Singular", [("x", None, None), ("y", None, None), ("z", None, None)], [],
                      [x - 1, y - 2 * x, (x + y) ** 2 - 9])
    aliases = eliminate_aliases(flat)
    space = reassemble.VariableSpace.build(flat, aliases)
    bigraph = space.graph([eq.residual for eq in aliases.equations])
    text = str(_reduced_singular_error(space.base_graph(bigraph), space, list(aliases.equations), flat))
    assert "ES001" in text and "no equation decides them): z" in text
