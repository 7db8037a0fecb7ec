"""Print symengine expressions as Python source over mangled names.

The printer walks the expression tree; a symbol is printed through the
`names` map (flat name -> code such as `y[3]`), so no text of the model
ever reaches the generated source: only numbers, our operators and the
math functions listed in `FUNCTIONS`. Scalar code uses the `math` module
(Python floats are several times faster than numpy scalars).
"""

from __future__ import annotations

from typing import Callable

import symengine as se

from . import symengine_api as api

FUNCTIONS = {
    "sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos", "atan": "atan",
    "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "asinh": "asinh", "acosh": "acosh",
    "atanh": "atanh", "log": "log", "floor": "_floor", "ceil": "_ceil", "abs": "abs",
    "sign": "_sign", "atan2": "atan2", "max": "max", "min": "min",
}
"""Kind of a math function (`symengine_api.MATH_FUNCTIONS`) -> name in the generated module's prelude."""

PRELUDE = """\
import math
from math import sin, cos, tan, asin, acos, atan, atan2, sinh, cosh, tanh, asinh, acosh, atanh, log, exp, sqrt
import numpy as np

inf = math.inf
nan = math.nan


def _floor(x):
    return float(math.floor(x))


def _ceil(x):
    return float(math.ceil(x))


def _sign(x):
    return (x > 0) - (x < 0)


def _sample(t, start, interval):
    q = (t - start) / interval
    if not -1e15 < q < 1e15:  # so many intervals away that no instant can be told apart
        return False
    k = round(q)
    return k >= 0 and abs(t - (start + k * interval)) <= 1e-9 * max(abs(interval), 1e-300)


def _pow(x, y):
    try:
        z = x ** y
    except (ZeroDivisionError, OverflowError):
        return nan
    return nan if type(z) is complex else z  # a negative base to a fractional power has no real value
"""
"""Imports and helpers every generated module starts with."""

TRANSPARENT = {"noEvent": 0, "smooth": 1, "homotopy": 0}
"""Uninterpreted functions that evaluate to one of their arguments (index) in continuous time."""

_RELATIONS = {api.LT: "<", api.LE: "<=", api.EQ: "==", api.NE: "!="}

_METHODS = {
    api.SYMBOL: "_symbol", api.DUMMY: "_symbol", api.PI: "_pi", api.E: "_e", api.INFINITY: "_infinity",
    api.NEGATIVE_INFINITY: "_negative_infinity", api.TRUE: "_true", api.FALSE: "_false",
    api.ADD: "_add", api.MUL: "_mul", api.POW: "_pow", api.PIECEWISE: "_piecewise",
    api.LT: "_relation", api.LE: "_relation", api.EQ: "_relation", api.NE: "_relation",
    api.AND: "_and", api.OR: "_or", api.NOT: "_not", api.CALL: "_call",
}
"""Kind -> name of the printing method (subclasses override methods, not this table)."""


class UnsupportedExpression(Exception):
    """An expression the generator cannot print (a bug or a missing feature)."""


class Printer:
    """Python source for symengine expressions; `names` maps symbol names to code."""

    def __init__(self, names: Callable[[str], str], calls: dict[str, str] | None = None,
                 frozen: dict | None = None) -> None:
        self.names = names
        self.calls = calls or {}
        """Uninterpreted function name -> generated Python function name, or a callable
        (printer, application) -> code."""
        self.frozen = frozen or {}
        """Relation (or `initial()` call) -> code of its value held since the last event (e.g. `p[12]`)."""

    def __call__(self, expr) -> str:
        return self.print(expr)

    def print(self, expr) -> str:
        kind = api.kind(expr)
        method = _METHODS.get(kind)
        if method is not None:
            return getattr(self, method)(expr)
        if kind in api.NUMBERS:
            value = float(expr)
            return repr(value) if value >= 0 else f"({value!r})"
        if kind in FUNCTIONS:
            return f"{FUNCTIONS[kind]}({', '.join(self.print(a) for a in expr.args)})"
        raise UnsupportedExpression(f"cannot generate code for {api.class_name(expr)}: {expr}")

    def _symbol(self, expr) -> str:
        return self.names(expr.name)

    def _pi(self, expr) -> str:
        return "math.pi"

    def _e(self, expr) -> str:
        return "math.e"

    def _infinity(self, expr) -> str:
        return "inf"

    def _negative_infinity(self, expr) -> str:
        return "(-inf)"

    def _true(self, expr) -> str:
        return "True"

    def _false(self, expr) -> str:
        return "False"

    def _add(self, expr) -> str:
        terms = [self.print(a) for a in expr.args]
        return "(" + " + ".join(terms) + ")"

    def _mul(self, expr) -> str:
        args = list(expr.args)
        if args and args[0] == -1:
            return "(-" + self._product(args[1:]) + ")"
        return self._product(args)

    def _product(self, args) -> str:
        return "(" + " * ".join(self.print(a) for a in args) + ")" if len(args) > 1 else self.print(args[0])

    def _pow(self, expr) -> str:
        base, exponent = expr.args
        if base == se.E:
            return f"exp({self.print(exponent)})"
        if exponent == se.Rational(1, 2):
            return f"sqrt({self.print(base)})"
        if exponent == -1:
            return f"(1.0 / {self.print(base)})"
        if exponent == 2:
            b = self.print(base)
            return f"({b} * {b})" if len(b) < 40 else f"({b} ** 2)"
        if exponent.is_integer and abs(int(exponent)) <= 4:
            return f"({self.print(base)} ** {int(exponent)})"
        return f"_pow({self.print(base)}, {self.print(exponent)})"

    def _piecewise(self, expr) -> str:
        args = expr.args
        pairs = [(args[i], args[i + 1]) for i in range(0, len(args), 2)]
        text = "nan"
        for value, condition in reversed(pairs):
            if condition == se.true:
                text = self.print(value)
            else:
                text = f"({self.print(value)} if {self.print(condition)} else {text})"
        return text

    def _relation(self, expr) -> str:
        if expr in self.frozen:
            return f"({self.frozen[expr]} > 0.5)"
        left, right = expr.args
        return f"({self.print(left)} {_RELATIONS[api.kind(expr)]} {self.print(right)})"

    def _and(self, expr) -> str:
        return "(" + " and ".join(self.print(a) for a in expr.args) + ")"

    def _or(self, expr) -> str:
        return "(" + " or ".join(self.print(a) for a in expr.args) + ")"

    def _not(self, expr) -> str:
        return f"(not {self.print(expr.args[0])})"

    def _call(self, expr) -> str:
        if expr in self.frozen:  # initial(): held like a relation
            return f"({self.frozen[expr]} > 0.5)"
        name = expr.get_name()
        if name in TRANSPARENT:
            return self.print(expr.args[TRANSPARENT[name]])
        if name == "terminal":  # true only after the last step, where no equation is evaluated any more
            return "False"
        if name == "sample":  # true at its instants (time events), false in between (MLS 3.7.5)
            return f"_sample(t, {', '.join(self.print(a) for a in expr.args)})"
        if name in self.calls:
            target = self.calls[name]
            if callable(target):  # prints the call itself (delay: it reads the expression's table)
                return target(self, expr)
            args = ", ".join(self.print(a) for a in expr.args)
            return target.format(args=args) if "{args}" in target else f"{target}({args})"
        raise UnsupportedExpression(f"no code for the function `{name}`")
