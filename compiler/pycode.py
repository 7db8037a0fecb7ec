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

FUNCTIONS = {
    "sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos", "atan": "atan",
    "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "asinh": "asinh", "acosh": "acosh",
    "atanh": "atanh", "log": "log", "floor": "_floor", "ceiling": "_ceil", "Abs": "abs",
    "sign": "_sign", "atan2": "atan2", "Max": "max", "Min": "min",
}
"""symengine function class name -> name in the generated module's prelude."""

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
    k = round((t - start) / interval)
    return k >= 0 and abs(t - (start + k * interval)) <= 1e-9 * max(abs(interval), 1e-300)


def _pow(x, y):
    try:
        return x ** y
    except (ZeroDivisionError, OverflowError):
        return nan
"""
"""Imports and helpers every generated module starts with."""

TRANSPARENT = {"noEvent": 0, "smooth": 1, "homotopy": 0}
"""Uninterpreted functions that evaluate to one of their arguments (index) in continuous time."""

_RELATIONS = {"StrictLessThan": "<", "LessThan": "<=", "Equality": "==", "Unequality": "!="}


class UnsupportedExpression(Exception):
    """An expression the generator cannot print (a bug or a missing feature)."""


class Printer:
    """Python source for symengine expressions; `names` maps symbol names to code."""

    def __init__(self, names: Callable[[str], str], calls: dict[str, str] | None = None,
                 frozen: dict | None = None) -> None:
        self.names = names
        self.calls = calls or {}
        """Uninterpreted function name -> generated Python function name."""
        self.frozen = frozen or {}
        """Relation (or `initial()` call) -> code of its value held since the last event (e.g. `p[12]`)."""

    def __call__(self, expr) -> str:
        return self.print(expr)

    def print(self, expr) -> str:
        kind = type(expr).__name__
        method = getattr(self, f"_{kind}", None)
        if method is not None:
            return method(expr)
        if getattr(expr, "is_Number", False):
            value = float(expr)
            return repr(value) if value >= 0 else f"({value!r})"
        if kind in FUNCTIONS:
            return f"{FUNCTIONS[kind]}({', '.join(self.print(a) for a in expr.args)})"
        raise UnsupportedExpression(f"cannot generate code for {kind}: {expr}")

    def _Symbol(self, expr) -> str:
        return self.names(expr.name)

    def _Dummy(self, expr) -> str:
        return self.names(expr.name)

    def _Pi(self, expr) -> str:
        return "math.pi"

    def _Exp1(self, expr) -> str:
        return "math.e"

    def _Infinity(self, expr) -> str:
        return "inf"

    def _NegativeInfinity(self, expr) -> str:
        return "(-inf)"

    def _BooleanTrue(self, expr) -> str:
        return "True"

    def _BooleanFalse(self, expr) -> str:
        return "False"

    def _Add(self, expr) -> str:
        terms = [self.print(a) for a in expr.args]
        return "(" + " + ".join(terms) + ")"

    def _Mul(self, expr) -> str:
        args = list(expr.args)
        if args and args[0] == -1:
            return "(-" + self._product(args[1:]) + ")"
        return self._product(args)

    def _product(self, args) -> str:
        return "(" + " * ".join(self.print(a) for a in args) + ")" if len(args) > 1 else self.print(args[0])

    def _Pow(self, expr) -> str:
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

    def _Piecewise(self, expr) -> str:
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
        return f"({self.print(left)} {_RELATIONS[type(expr).__name__]} {self.print(right)})"

    _StrictLessThan = _LessThan = _Equality = _Unequality = _relation

    def _And(self, expr) -> str:
        return "(" + " and ".join(self.print(a) for a in expr.args) + ")"

    def _Or(self, expr) -> str:
        return "(" + " or ".join(self.print(a) for a in expr.args) + ")"

    def _Not(self, expr) -> str:
        return f"(not {self.print(expr.args[0])})"

    def _FunctionSymbol(self, expr) -> str:
        if expr in self.frozen:  # initial(): held like a relation
            return f"({self.frozen[expr]} > 0.5)"
        name = expr.get_name()
        if name in TRANSPARENT:
            return self.print(expr.args[TRANSPARENT[name]])
        if name in self.calls:
            target, args = self.calls[name], ", ".join(self.print(a) for a in expr.args)
            return target.format(args=args) if "{args}" in target else f"{target}({args})"
        raise UnsupportedExpression(f"no code for the function `{name}`")
