"""The faster code paths of code generation give what the plain ones give.

- `events._relations` (iterative) finds the relations of the recursive
  definition in the same order (the order numbers the held relations);
- `symbolic.partials` equals `symbolic.differentiate` symbol by symbol,
  also through non-smooth calls that need rewriting.
"""

import symengine as se

from mphlang.compiler import symbolic
from mphlang.compiler.events import _is_no_event, _is_smooth, _relations

x, y, z = (symbolic.var(n) for n in ("x", "y", "z"))
no_event, smooth = symbolic.function("noEvent"), symbolic.function("smooth")


def _recursive_relations(expr, found: list) -> None:
    """The definition: preorder, arguments left to right, pruned at noEvent and smooth(n >= 1)."""
    if isinstance(expr, se.FunctionSymbol) and (expr.get_name() == "noEvent" or _is_smooth(expr)):
        return
    if type(expr).__name__ in ("StrictLessThan", "LessThan"):
        if any(_is_no_event(arg) for arg in expr.args):
            return
        found.append(expr)
    for arg in getattr(expr, "args", ()):
        if isinstance(arg, se.Basic):
            _recursive_relations(arg, found)


def _expressions():
    inner = se.Piecewise((x, y < z), (2 * y, True))
    yield x + 3 * y - se.Rational(1, 2)
    yield se.Piecewise((inner, x < 1), (se.sin(z) * inner, x <= y), (0, True)) + se.Piecewise((z, z > 2), (1, True))
    yield no_event(se.Piecewise((x, x < y), (y, True))) + se.Piecewise((1, no_event(x) < no_event(z)), (0, True))
    yield smooth(1, se.Piecewise((x, x < 0), (0, True))) + smooth(0, se.Piecewise((y, y < 0), (0, True)))
    yield se.Piecewise((se.Piecewise((1, z < y), (2, True)), se.And(x < 1, y < 2)), (3, True)) * se.exp(x)


def test_iterative_relations_match_the_recursive_definition():
    for expr in _expressions():
        expected, found = [], []
        _recursive_relations(expr, expected)
        _relations(expr, found)
        assert found == expected, expr
    assert len(found) == 3  # z < y, x < 1, y < 2 of the last expression


def test_partials_match_differentiate():
    expressions = [*_expressions(), se.Abs(x - y) * z + se.Max(x, z), se.sign(x) * y + se.floor(z) * x]
    for expr in expressions:
        symbols = sorted(expr.free_symbols, key=lambda s: s.name)
        assert symbolic.partials(expr, symbols) == [symbolic.differentiate(expr, s) for s in symbols], expr


def test_fast_call_tests_match_atoms():
    homotopy = symbolic.function("homotopy")
    expressions = [*_expressions(), se.Abs(x - y) * z, se.sign(x) + 1, homotopy(x * y, x) + z, x + homotopy(y, 0) ** 2]
    for expr in expressions:
        calls = expr.atoms(se.Function)
        assert symbolic._has_rewritable_call(expr) == any(symbolic._needs_rewrite(f) for f in calls), expr
        assert symbolic.has_homotopy(expr) == any(symbolic.function_name(f) == "homotopy" for f in calls), expr
