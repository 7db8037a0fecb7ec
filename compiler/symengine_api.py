"""The one adapter to the symbolic engine's classes: what kind of expression is this?

Every stage that asks of a symengine value "is it a relation, a call of an
uninterpreted function, a piecewise, a number?" asks here, and gets one of
our own kind names (`ADD`, `CALL`, `"sin"`, ...). The answer is decided by
`isinstance` on symengine's public classes (or on the classes of its public
singletons such as `symengine.true`), never by a class *name*: releases
rename classes (0.16 turned the applied undefined function `FunctionSymbol`
into `AppliedUndef`) and move them between modules, but keep these public.

The decision is made once per Python class and memoised, so `kind(expr)`
costs one dict lookup: the walks of code generation call it for every node.

Tested on symengine 0.11 through 0.16 (ci/min-versions.txt and the newest
release in CI).
"""

from __future__ import annotations

import symengine as se

# ---------------------------------------------------------------- kind names

SYMBOL = "symbol"
DUMMY = "dummy"
INTEGER = "integer"
RATIONAL = "rational"
FLOAT = "float"
INFINITY = "infinity"
NEGATIVE_INFINITY = "-infinity"
COMPLEX_INFINITY = "zoo"
NAN = "nan"
NUMBER = "number"
"""A number of another kind (complex, arbitrary precision): printed through `float`."""
PI = "pi"
E = "e"
ADD = "add"
MUL = "mul"
POW = "pow"
PIECEWISE = "piecewise"
LT = "<"
LE = "<="
EQ = "=="
NE = "<>"
AND = "and"
OR = "or"
NOT = "not"
TRUE = "true"
FALSE = "false"
CALL = "call"
"""An application of an uninterpreted function (`noEvent(x)`, `sample(0, 1)`, a user function)."""
DERIVATIVE = "derivative"
OTHER = "other"
"""Anything this table does not know: a printer refuses it with the symengine class in the message."""

MATH_FUNCTIONS: dict[str, type] = {
    "sin": se.sin, "cos": se.cos, "tan": se.tan, "asin": se.asin, "acos": se.acos, "atan": se.atan,
    "sinh": se.sinh, "cosh": se.cosh, "tanh": se.tanh, "asinh": se.asinh, "acosh": se.acosh,
    "atanh": se.atanh, "log": se.log, "abs": se.Abs, "sign": se.sign, "floor": se.floor,
    "ceil": se.ceiling, "atan2": se.atan2, "max": se.Max, "min": se.Min,
}
"""Interpreted functions of symengine, by their Modelica name (the kind `kind` returns for them).
`exp(x)` and `sqrt(x)` are powers in symengine (`E**x`, `x**(1/2)`)."""

RELATIONS = frozenset({LT, LE, EQ, NE})
LOGIC = frozenset({AND, OR, NOT})
BOOLEAN_ATOMS = frozenset({TRUE, FALSE})
NUMBERS = frozenset({INTEGER, RATIONAL, FLOAT, INFINITY, NEGATIVE_INFINITY, COMPLEX_INFINITY, NAN, NUMBER})
CONSTANTS = frozenset({PI, E})
LEAVES = NUMBERS | CONSTANTS | BOOLEAN_ATOMS | frozenset({SYMBOL, DUMMY})
"""Kinds without arguments: a walk skips them."""
ARITHMETIC = frozenset({ADD, MUL, POW})
"""Kinds that are operators, not calls: a search for calls only descends into them."""

# Classes in the order they are tested: a subclass before its base (Dummy before Symbol,
# NaN before Number, ...). The singletons' classes come from public values, not module paths.
_CLASSES: list[tuple[type, str]] = [
    (se.Dummy, DUMMY), (se.Symbol, SYMBOL),
    (type(se.nan), NAN), (type(se.oo), INFINITY), (type(-se.oo), NEGATIVE_INFINITY),
    (type(se.zoo), COMPLEX_INFINITY),
    (se.Integer, INTEGER), (se.Rational, RATIONAL), (se.Float, FLOAT), (se.Number, NUMBER),
    (type(se.pi), PI), (type(se.E), E),
    (se.Add, ADD), (se.Mul, MUL), (se.Pow, POW), (se.Piecewise, PIECEWISE),
    (se.StrictLessThan, LT), (se.LessThan, LE), (se.Equality, EQ), (se.Unequality, NE),
    (se.And, AND), (se.Or, OR), (se.Not, NOT),
    (type(se.true), TRUE), (type(se.false), FALSE),
    (se.FunctionSymbol, CALL), (se.Derivative, DERIVATIVE),
] + [(cls, name) for name, cls in MATH_FUNCTIONS.items()]

_KIND_OF_CLASS: dict[type, str] = {}


def _classify(cls: type) -> str:
    for base, name in _CLASSES:
        if issubclass(cls, base):
            return name
    return OTHER


def kind(expr) -> str:
    """Our kind name of symengine value `expr` (`OTHER` for what is not a symengine expression)."""
    cls = type(expr)
    found = _KIND_OF_CLASS.get(cls)
    if found is None:
        found = _KIND_OF_CLASS[cls] = _classify(cls) if issubclass(cls, se.Basic) else OTHER
    return found


def class_name(expr) -> str:
    """symengine's class name of `expr`, for messages only (never for decisions)."""
    return type(expr).__name__


def call_name(expr) -> str | None:
    """The function name of an uninterpreted function application, else None."""
    return expr.get_name() if kind(expr) == CALL else None


def is_call(expr, name: str | None = None) -> bool:
    """Whether `expr` applies an uninterpreted function (called `name`, when given)."""
    return kind(expr) == CALL and (name is None or expr.get_name() == name)


def is_relation(expr) -> bool:
    """Whether `expr` is `<`, `<=`, `==` or `<>` (symengine writes `a > b` as `b < a`)."""
    return kind(expr) in RELATIONS


def is_boolean(expr) -> bool:
    """Whether `expr` is a Boolean value: a relation, `and`/`or`/`not`, `true` or `false`."""
    found = kind(expr)
    return found in RELATIONS or found in LOGIC or found in BOOLEAN_ATOMS


def is_boolean_atom(expr) -> bool:
    """Whether `expr` is symengine's `true` or `false`."""
    return kind(expr) in BOOLEAN_ATOMS


def is_number(expr) -> bool:
    """Whether `expr` is a symengine number (integer, rational, float, infinities, nan)."""
    return kind(expr) in NUMBERS


REAL_NUMBERS = frozenset({INTEGER, RATIONAL, FLOAT, INFINITY, NEGATIVE_INFINITY})


def is_real_constant(expr) -> bool:
    """Whether `expr` is a real number without symbols: 2, 1/3, pi, log(2), sqrt(2)*pi; not
    `sqrt(-1)` (I), `log(0)` (zoo), nan, a Boolean or an expression in symbols."""
    found = kind(expr)
    if found in REAL_NUMBERS or found in CONSTANTS:
        return True
    if found in (COMPLEX_INFINITY, NAN) or found == OTHER and not isinstance(expr, se.Basic):
        return False
    if is_boolean(expr) or expr.free_symbols:
        return False
    try:
        return complex(expr.n()).imag == 0
    except (RuntimeError, TypeError, ValueError):  # zoo or nan inside: not a number
        return False


def real_constant(expr) -> float:
    """The value of an expression for which `is_real_constant` holds."""
    try:
        return float(expr)
    except (RuntimeError, TypeError, ValueError):
        return complex(expr.n()).real


def is_symbol(expr) -> bool:
    """Whether `expr` is a symbol (a `Dummy` included)."""
    found = kind(expr)
    return found == SYMBOL or found == DUMMY


def relation_class(name: str) -> type:
    """The symengine class that builds relation `name` (one of `RELATIONS`) from two operands."""
    return {LT: se.StrictLessThan, LE: se.LessThan, EQ: se.Equality, NE: se.Unequality}[name]


def any_node(expr, predicate, descend=None) -> bool:
    """Whether some node of `expr` satisfies `predicate`: an iterative depth-first walk (no
    recursion on user-controlled depth) that skips leaves and stops at the first hit.
    `descend(node)`, when given, says whether to search below a node."""
    pending = [expr]
    while pending:
        node = pending.pop()
        if kind(node) in LEAVES:
            continue
        if predicate(node):
            return True
        if descend is None or descend(node):
            pending.extend(getattr(node, "args", ()))
    return False


def any_call(expr, predicate) -> bool:
    """Whether some call (a node that is neither a leaf nor arithmetic) of `expr` satisfies
    `predicate`; stops at the first. symengine's `atoms` builds a set per node, which made
    such tests most of the cost of a derivative."""
    pending = [expr]
    while pending:
        node = pending.pop()
        found = kind(node)
        if found in LEAVES:
            continue
        if found not in ARITHMETIC and predicate(node):
            return True
        pending.extend(node.args)
    return False
