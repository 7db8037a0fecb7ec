"""Round trip: `parse(print(x)) == x` for every .mph file in the repository and for generated trees.

Generated expressions cover every operator at random nesting, so the printer's parentheses are
checked against the parser's precedence in both directions; generated declarations cover every
prefix, dimension, modifier, description and annotation form.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mphlang.lang import ast
from mphlang.lang.diagnostics import CompileError
from mphlang.lang.parser import parse, parse_file
from mphlang.lang.printer import print_expr, print_module

ROOT = Path(__file__).resolve().parents[2]
TESTS = ROOT / "tests"
MPH_FILES = sorted(p for p in ROOT.rglob("*.mph") if ".git" not in p.parts)


@pytest.mark.parametrize("path", MPH_FILES, ids=[str(p.relative_to(ROOT)) for p in MPH_FILES])
def test_every_repository_file_round_trips(path):
    """Library, models and benchmarks must parse; under tests/ a file may be a deliberate syntax error."""
    try:
        module = parse_file(path)
    except CompileError:
        if TESTS in path.parents:
            pytest.skip("a negative test input")
        raise
    text = print_module(module)
    assert parse(text, "<printed>") == module
    assert print_module(parse(text)) == text  # printing is a fixed point


def test_the_repository_has_files_to_round_trip():
    assert MPH_FILES


# ---------------------------------------------------------------- strategies

KEYWORDS = set("""algorithm and annotation block break class connect connector constant constrainedby der
discrete each else elseif elsewhen encapsulated end enumeration equation expandable extends external false
final flow for function if import impure in initial inner input loop model not operator or outer output
package parameter partial protected public pure record redeclare replaceable return stream then true type
when while within""".split())

names = st.from_regex(r"[a-zA-Z_][a-zA-Z0-9_]{0,6}", fullmatch=True).filter(lambda s: s not in KEYWORDS)
numbers = st.one_of(
    st.integers(min_value=0, max_value=10**12).map(lambda v: ast.Number(v, True)),
    st.floats(min_value=0, max_value=1e300, allow_nan=False, allow_infinity=False)
      .map(lambda v: ast.Number(abs(v), False)),
)
subscripts = st.one_of(
    st.just(ast.Colon()), st.just(ast.End()), numbers,
    st.builds(lambda op, n: ast.BinaryOp(op, ast.End(), n), st.sampled_from(["+", "-"]), numbers),
)


@st.composite
def refs(draw, with_subscripts: bool = True):
    count = draw(st.integers(1, 3))
    parts = []
    for _ in range(count):
        subs = tuple(draw(st.lists(subscripts, max_size=2))) if with_subscripts else ()
        parts.append(ast.RefPart(draw(names), subs))
    return ast.ComponentRef(tuple(parts), draw(st.booleans()))


leaves = st.one_of(numbers, st.builds(ast.Boolean, st.booleans()), st.builds(ast.String, st.text(max_size=8)),
                   refs())
BINARY_OPS = ["+", "-", "*", "/", "^", ".+", ".-", ".*", "./", ".^", "==", "<>", "<", "<=", ">", ">=", "and", "or"]


def _compound(children):
    return st.one_of(
        st.builds(ast.BinaryOp, st.sampled_from(BINARY_OPS), children, children),
        st.builds(ast.UnaryOp, st.sampled_from(["-", "+", "not"]), children),
        st.builds(ast.IfExpr, st.lists(st.tuples(children, children), min_size=1, max_size=2).map(tuple),
                  children),
        st.builds(ast.Range, children, children, st.none() | children),
        st.builds(ast.Call, refs(with_subscripts=False), st.lists(children, max_size=2).map(tuple),
                  st.lists(st.builds(ast.NamedArg, names, children), max_size=1).map(tuple)),
        st.builds(ast.ArrayConstructor, st.lists(children, min_size=1, max_size=3).map(tuple)),
        st.builds(ast.Matrix, st.lists(st.lists(children, min_size=1, max_size=2).map(tuple),
                                       min_size=1, max_size=2).map(tuple)),
    )


expressions = st.recursive(leaves, _compound, max_leaves=12)


def _wrap_expression(expr) -> ast.Module:
    eq = ast.SimpleEquation(ast.ComponentRef((ast.RefPart("x"),)), expr)
    body = ast.LongClassBody(equations=(ast.EquationSection((eq,)),), end_name="M")
    return ast.Module((ast.ClassDef("M", "model", body),))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(expressions)
def test_generated_expressions_round_trip(expr):
    module = _wrap_expression(expr)
    text = print_module(module)
    assert parse(text) == module, text
    assert print_expr(parse(text).classes[0].body.equations[0].equations[0].rhs) == print_expr(expr)


descriptions = st.one_of(st.just(""), st.text(max_size=6))


@st.composite
def modifications(draw, depth: int = 2):
    arguments = ()
    if depth > 0 and draw(st.booleans()):
        arguments = tuple(draw(st.lists(element_modifications(depth - 1), max_size=3)))
    binding = draw(st.none() | expressions)
    if binding is not None and not arguments and draw(st.booleans()):
        return ast.Modification((), binding)
    return ast.Modification(arguments, binding)


@st.composite
def element_modifications(draw, depth: int):
    name = tuple(draw(st.lists(names, min_size=1, max_size=3)))
    return ast.ElementModification(name, draw(st.none() | modifications(depth)), draw(st.booleans()),
                                   draw(st.booleans()), draw(descriptions))


prefixes = st.builds(ast.TypePrefix, st.booleans(), st.sampled_from([None, "parameter", "constant", "discrete"]),
                     st.sampled_from([None, "input", "output"]))
dims = st.lists(st.one_of(numbers, refs(with_subscripts=False), st.just(ast.Colon())), max_size=2).map(tuple)
annotations = st.none() | st.builds(ast.Annotation, st.lists(element_modifications(1), max_size=2).map(tuple))


@st.composite
def components(draw):
    return ast.Component(draw(names), draw(refs(with_subscripts=False)), draw(prefixes), draw(st.booleans()),
                         draw(dims), draw(dims), draw(st.none() | modifications()), draw(descriptions),
                         draw(annotations), draw(st.booleans()))


# 75 examples: each parses a class of up to four declarations twice (70 ms); the suite's most
# expensive property test, and every run draws new ones
@settings(max_examples=75, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(components(), min_size=1, max_size=4))
def test_generated_declarations_round_trip(comps):
    body = ast.LongClassBody(elements=tuple(comps), end_name="M")
    module = ast.Module((ast.ClassDef("M", "model", body),))
    text = print_module(module)
    assert parse(text) == module, text
