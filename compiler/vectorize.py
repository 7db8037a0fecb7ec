"""Group expressions by shape and print each large group as one numpy statement.

Equations that come from one source equation over a component array or a
`for` loop differ only in the places of their symbols. Printing an
expression with every leaf (a `y`, `yp`, `p`, `u` element or a held
relation) replaced by a numbered slot in order of first appearance gives
its *shape*; expressions of one shape are evaluated together as

    out[ROWS] = <shape with slot j := y[IDX_j]>

where `IDX_j` holds the j-th leaf of every member. Index arrays that are
arithmetic progressions become slices (views, no copy); the others are
module-level numpy arrays (data, not code). Groups smaller than
`MIN_GROUP` stay scalar Python (faster for a few elements).

The shape key is the printed text, so it follows symengine's argument
order: two instances whose terms sort differently get two keys. That
splits a group, never merges unequal shapes, and is deterministic (the
order depends only on the expressions).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field

import symengine as se

from . import symengine_api as api
from .pycode import FUNCTIONS, TRANSPARENT, Printer, UnsupportedExpression

MIN_GROUP = 32
"""Fewest members a shape needs to be emitted as one numpy statement. Measured on the mass chain
(2026-12-12): a numpy statement costs ~1 us per operation whatever its length, scalar code ~50 ns
per element and operation, so scalar wins below ~40 elements (N = 10: 4 us scalar against 14 us
vectorised for the residual, N = 40: equal)."""

NUMPY_FUNCTIONS = {
    "sin": "np.sin", "cos": "np.cos", "tan": "np.tan", "asin": "np.arcsin", "acos": "np.arccos",
    "atan": "np.arctan", "sinh": "np.sinh", "cosh": "np.cosh", "tanh": "np.tanh", "asinh": "np.arcsinh",
    "acosh": "np.arccosh", "atanh": "np.arctanh", "log": "np.log", "floor": "np.floor",
    "ceil": "np.ceil", "abs": "np.abs", "sign": "np.sign", "atan2": "np.arctan2", "max": "np.maximum",
    "min": "np.minimum",
}
"""Kind of a math function -> numpy ufunc (elementwise over the group)."""

_LEAF = re.compile(r"(y|yp|p|u)\[(\d+)\]")
# A leaf is printed before numbering as `\x01kind:index\x02` (control characters are never in code).
_IDENTITY = re.compile(":\\d+\x02")
_ARRAY = {"y": "_Y", "yp": "_YP", "p": "_P", "u": "_U"}
"""Leaf kind -> name of the numpy array in the generated function."""
ARRAYS_LINE = "    _Y = y; _YP = yp; _P = p; _U = u"
"""Keeps the numpy arrays under their own names before the scalar code turns y, yp, p, u into lists."""


_HALF = se.Rational(1, 2)


class NotVectorizable(Exception):
    """The expression has a part without an elementwise numpy form (a call of a model function)."""


def _numbered(text: str) -> tuple[str, tuple]:
    """`text` with its leaf markers `\x01kind:index\x02` replaced by slots `{k}` numbered in order of
    first appearance, and the leaves in slot order (a split, cheaper than a regex callback per leaf)."""
    parts = text.split("\x01")
    pieces = [parts[0]]
    leaves: list[tuple[str, int]] = []
    slots: dict[str, str] = {}
    for part in parts[1:]:
        marker, rest = part.split("\x02", 1)
        slot = slots.get(marker)
        if slot is None:
            kind, index = marker.split(":")
            slot = slots[marker] = f"{{{len(leaves)}}}"
            leaves.append((kind, int(index)))
        pieces += (slot, rest)
    return "".join(pieces), tuple(leaves)


class ShapePrinter(Printer):
    """Prints numpy code with numbered slots `{k}` for the leaves; records the leaves in order."""

    def __init__(self, base: Printer) -> None:
        super().__init__(self._symbol_slot, {}, {})
        self.base = base
        self._memo: dict = {}
        """Text of every subexpression printed so far, leaves marked with their identity. The text of
        a subexpression does not depend on where it occurs, so the memo serves all expressions of a
        `group_by_shape` call: closed-form values substituted into many outputs and Jacobian entries
        repeat whole subtrees, each printed once."""
        self._keys: dict = {}
        """Subexpression -> its sort key (`_key`), memoised like the text."""
        self._shapes: dict = {}
        """Expression -> its `shape`, memoised: many expressions occur more than once."""
        self._arithmetic = {api.ADD: self._add, api.MUL: self._mul, api.POW: self._pow, api.SYMBOL: self._symbol}
        """Kind -> printing method for the kinds that are no numpy function (same as `Printer.print`)."""

    def shape(self, expr) -> tuple[str, tuple]:
        """(shape text, leaves in slot order) of `expr`.

        One pass prints the leaves as identity markers, so that commutative
        arguments can be sorted by their text without identities; the markers
        are then numbered in order of first appearance.
        """
        if getattr(expr, "is_Number", False):  # most Jacobian entries: constants and single symbols
            return Printer.print(self, expr), ()
        if api.kind(expr) == api.SYMBOL:
            match = _LEAF.fullmatch(self.base.names(expr.name))
            if match is not None:
                return "{0}", ((match[1], int(match[2])),)
        shape = self._shapes.get(expr)
        if shape is None:  # outputs and Jacobian entries repeat whole expressions (f = f_c + f_d and -f)
            shape = self._shapes[expr] = _numbered(self._text(expr))
        return shape

    def _slot(self, code: str) -> str:
        match = _LEAF.fullmatch(code)
        if match is None:
            if code == "t":
                return "t"
            raise NotVectorizable(code)
        return f"\x01{match[1]}:{match[2]}\x02"

    def _symbol_slot(self, name: str) -> str:
        return self._slot(self.base.names(name))

    def print(self, expr) -> str:
        kind = api.kind(expr)
        method = self._arithmetic.get(kind)
        if method is not None:  # the common kinds, without building a method name per node
            return method(expr)
        if kind in FUNCTIONS and kind in NUMPY_FUNCTIONS:
            return f"{NUMPY_FUNCTIONS[kind]}({', '.join(self._text(a) for a in expr.args)})"
        return super().print(expr)

    def _text(self, expr) -> str:
        """`print(expr)`, memoised."""
        text = self._memo.get(expr)
        if text is None:
            text = self._memo[expr] = self.print(expr)
        return text

    def _key(self, expr) -> str:
        """Sort key of a commutative argument: its text with every leaf reduced to its kind."""
        key = self._keys.get(expr)
        if key is None:
            key = self._keys[expr] = _IDENTITY.sub("\x02", self._text(expr))
        return key

    def _ordered(self, args) -> list:
        """Commutative arguments sorted by their text with anonymous leaves (numbers first, as printed):
        instances whose symbols sort differently in symengine get one shape."""
        numbers, rest = [], []
        for a in args:
            (numbers if a.is_Number else rest).append(a)
        return numbers + sorted(rest, key=self._key)

    def _product(self, args) -> str:
        return "(" + " * ".join(self._text(a) for a in args) + ")" if len(args) > 1 else self._text(args[0])

    def _add(self, expr) -> str:
        """Negative terms as subtraction: `a - b` is one numpy operation where `a + (-b)` is two."""
        plus, minus = [], []
        for term in self._ordered(expr.args):
            if _is_negative(term):
                minus.append(self._text(-term))
            else:
                plus.append(self._text(term))
        text = " + ".join(plus) if plus else "-" + minus.pop(0)
        return "(" + text + "".join(f" - {m}" for m in minus) + ")"

    def _mul(self, expr) -> str:
        args = self._ordered(expr.args)
        if api.kind(args[0]) == api.INTEGER and args[0] == -1:
            return "(-" + self._product(args[1:]) + ")"
        return self._product(args)

    def _pow(self, expr) -> str:
        base, exponent = expr.args
        kind = api.kind(exponent)
        if api.kind(base) == api.E:
            return f"np.exp({self._text(exponent)})"
        if kind == api.RATIONAL and exponent == _HALF:
            return f"np.sqrt({self._text(base)})"
        if kind == api.INTEGER and exponent == -1:
            return f"(1.0 / {self._text(base)})"
        if exponent.is_integer and abs(int(exponent)) <= 4:
            return f"({self._text(base)} ** {int(exponent)})"
        return f"np.power({self._text(base)}, {self._text(exponent)})"

    def _piecewise(self, expr) -> str:
        args = expr.args
        pairs = [(args[i], args[i + 1]) for i in range(0, len(args), 2)]
        text = "nan"
        for value, condition in reversed(pairs):
            if api.kind(condition) == api.TRUE:
                text = self.print(value)
            else:
                text = f"np.where({self.print(condition)}, {self.print(value)}, {text})"
        return text

    def _relation(self, expr) -> str:
        if expr in self.base.frozen:
            return f"({self._slot(self.base.frozen[expr])} > 0.5)"
        return super()._relation(expr)

    def _and(self, expr) -> str:
        return "np.logical_and.reduce([" + ", ".join(self.print(a) for a in expr.args) + "])"

    def _or(self, expr) -> str:
        return "np.logical_or.reduce([" + ", ".join(self.print(a) for a in expr.args) + "])"

    def _not(self, expr) -> str:
        return f"np.logical_not({self.print(expr.args[0])})"

    def _call(self, expr) -> str:
        if expr in self.base.frozen:  # initial(): held in p like a relation
            return f"({self._slot(self.base.frozen[expr])} > 0.5)"
        name = expr.get_name()
        if name in TRANSPARENT:
            return self.print(expr.args[TRANSPARENT[name]])
        raise NotVectorizable(name)


def _is_negative(term) -> bool:
    """A negative number, or a product with a negative numeric coefficient (printed after a minus)."""
    if getattr(term, "is_Number", False):
        return float(term) < 0
    if api.kind(term) == api.MUL:
        first = term.args[0]
        return getattr(first, "is_Number", False) and float(first) < 0
    return False


@dataclass
class Group:
    """Expressions of one shape: their positions in the output and their leaves, slot by slot."""

    shape: str
    positions: list[int] = field(default_factory=list)
    leaves: list[tuple] = field(default_factory=list)


def group_by_shape(exprs, printer: Printer, min_group: int | None = None) -> tuple[list[Group], list[int]]:
    """(groups of at least `min_group` members (default `MIN_GROUP`), positions of the expressions left scalar).

    Groups come in the order of their first member, members in expression
    order, so the result depends only on `exprs`. Only a plain `Printer`
    (whose leaves are `y[i]`, `yp[i]`, `p[k]`, `u[k]`) is vectorised.
    """
    min_group = MIN_GROUP if min_group is None else min_group  # read at call time: benchmarks compare with scalar code
    if type(printer) is not Printer or len(exprs) < min_group:
        return [], list(range(len(exprs)))
    shaper = ShapePrinter(printer)
    groups: dict[tuple, Group] = {}
    scalar = []
    for position, expr in enumerate(exprs):
        try:
            text, leaves = shaper.shape(expr)
        except (NotVectorizable, UnsupportedExpression):
            scalar.append(position)
            continue
        key = (text, tuple(kind for kind, _ in leaves))  # a slot must hold one kind in every member
        group = groups.setdefault(key, Group(text))
        group.positions.append(position)
        group.leaves.append(leaves)
    large = []
    for group in groups.values():
        if len(group.positions) >= min_group:
            large.append(group)
        else:
            scalar.extend(group.positions)
    return large, sorted(scalar)


class IndexTable:
    """Module-level index arrays of the generated code, named `_IX0`, `_IX1`, ... in order of use."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.arrays: list[list[int]] = []
        self.module_lines: list[str] = []
        """Module-level statements after the arrays (templates of constant values)."""

    def index(self, values) -> str:
        """Code selecting `values` from an array: `[k]`, a slice `[a:b:s]` or `[_IXn]`."""
        values = [int(v) for v in values]
        first = values[0]
        if all(v == first for v in values):
            return f"[{first}]"
        step = values[1] - first
        if step > 0 and all(values[k] - values[k - 1] == step for k in range(2, len(values))):
            stop = values[-1] + 1
            return f"[{first}:{stop}]" if step == 1 else f"[{first}:{stop}:{step}]"
        self.arrays.append(values)
        return f"[{self.prefix}{len(self.arrays) - 1}]"

    def array(self, values) -> str:
        """The name of a module-level index array holding `values`."""
        self.arrays.append([int(v) for v in values])
        return f"{self.prefix}{len(self.arrays) - 1}"

    def source(self) -> str:
        """Module-level definitions of the index arrays, then `module_lines`."""
        return "\n".join([*self._array_lines(), *self.module_lines])

    def _array_lines(self) -> list[str]:
        return [f"{self.prefix}{k} = np.array(json.loads('{json.dumps(values, separators=(',', ':'))}'), dtype=np.int64)"
                for k, values in enumerate(self.arrays)]


def group_statement(group: Group, target: str, table: IndexTable) -> str:
    """`target[positions] = <shape over the leaves' arrays>` (one numpy statement)."""
    slots = []
    for j in range(len(group.leaves[0])):
        kind = group.leaves[0][j][0]
        slots.append(_ARRAY[kind] + table.index([leaves[j][1] for leaves in group.leaves]))
    return f"{target}{table.index(group.positions)} = {group.shape.format(*slots)}"


def needs_errstate(statements: list[str]) -> bool:
    """Whether numpy could warn (division, powers, math functions, selections) in `statements`."""
    return any("/" in s or "np." in s or "**" in s for s in statements)


class GatheredLeaves:
    """Scalar code over Python lists of only the leaves it uses (`y = _Y[_IXk].tolist()`).

    Converting whole arrays with `tolist()` costs more than the few scalar
    expressions left beside the numpy statements; `printer` renumbers each
    leaf into its gathered list, in order of first use.
    """

    def __init__(self, base: Printer) -> None:
        self.base = base
        self.used: dict[str, dict[int, int]] = {kind: {} for kind in _ARRAY}
        frozen = {relation: self._local(code) for relation, code in base.frozen.items()}
        self.printer = Printer(lambda name: self._local(base.names(name)), base.calls, frozen)

    def _local(self, code: str) -> str:
        match = _LEAF.fullmatch(code)
        if match is None:
            return code
        places = self.used[match[1]]
        return f"{match[1]}[{places.setdefault(int(match[2]), len(places))}]"

    def lines(self, table: IndexTable) -> list[str]:
        """The gathering statements (after the expressions were printed)."""
        lines = []
        for kind, places in self.used.items():
            if places:
                lines.append(f"    {kind} = {_ARRAY[kind]}[{table.array(list(places))}].tolist()")
        return lines
