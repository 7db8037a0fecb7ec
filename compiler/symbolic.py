"""The symbolic engine and its conventions: the one place expressions become symengine.

Why symengine: it is sympy-compatible but builds and differentiates
expressions about 100x faster (16 us against 1.5 ms per small equation on
this machine), so a 100,000-equation model compiles in seconds, not hours.
sympy is used only where it prints better (LaTeX).

Conventions every stage relies on:
- A flat variable or parameter `a.b[2].c` is `Symbol("a.b[2].c")`.
- `time` is `Symbol("time")`.
- The derivative of `x` is its own symbol `Symbol("der(x)")`; the second
  derivative `Symbol("der(der(x))")`. So incidence is just free symbols,
  and d/dt of an expression is the chain rule over them (`time_derivative`).
- `pre(x)` is `Symbol("pre(x)")`: a value held from before the event.
- Calls that are not plain math (`noEvent`, `smooth`, `sample`, `edge`,
  `change`, `initial`, `terminal`, `homotopy`, user functions that were not
  inlined) are uninterpreted functions named as in Modelica, so later
  stages can find them by name (`function_name`).
"""

from __future__ import annotations

import math

from dataclasses import replace
from typing import Callable, Iterable

import symengine as se

from . import symengine_api as api

TIME = se.Symbol("time")

_DER_PREFIX = "der("
_PRE_PREFIX = "pre("


def var(name: str) -> se.Symbol:
    """The symbol of flat variable `name`."""
    return se.Symbol(name)


def der(symbol: se.Symbol) -> se.Symbol:
    """The symbol of the time derivative of `symbol` (nested for higher orders)."""
    return se.Symbol(f"{_DER_PREFIX}{symbol.name})")


def pre(symbol: se.Symbol) -> se.Symbol:
    """The symbol of the left limit `pre(x)`."""
    return se.Symbol(f"{_PRE_PREFIX}{symbol.name})")


def is_der(symbol: se.Symbol) -> bool:
    """Whether `symbol` is a derivative symbol `der(...)`."""
    return symbol.name.startswith(_DER_PREFIX)


def is_pre(symbol: se.Symbol) -> bool:
    """Whether `symbol` is a `pre(...)` symbol."""
    return symbol.name.startswith(_PRE_PREFIX)


def underlying(symbol: se.Symbol) -> tuple[str, int]:
    """(base variable name, derivative order) of a possibly-derivative symbol."""
    name, order = symbol.name, 0
    while name.startswith(_DER_PREFIX):
        name, order = name[len(_DER_PREFIX):-1], order + 1
    return name, order


def derivative_symbol(name: str, order: int) -> se.Symbol:
    """The symbol of the `order`-th derivative of variable `name`."""
    symbol = var(name)
    for _ in range(order):
        symbol = der(symbol)
    return symbol


_FUNCTIONS: dict[str, se.FunctionSymbol] = {}


def function(name: str) -> Callable[..., se.Expr]:
    """The uninterpreted function called `name` (cached, so identity is stable)."""
    if name not in _FUNCTIONS:
        _FUNCTIONS[name] = se.Function(name)
    return _FUNCTIONS[name]


KEPT_MARK = "#"
"""Separates a kept function's name from its call signature in the names of its applications."""
PARTIAL_MARK = "'"
"""Appended once per order to a kept call's name for its partial derivatives."""


def kept_call_key(function_name: str, input_shapes) -> str:
    """The name of the applications of a kept function called with arguments of these sizes:
    `f#` for scalars only, `f#3;;2x2` for a vector of 3, a scalar and a 2x2 matrix."""
    signature = ";".join("x".join(str(n) for n in shape) for shape in input_shapes)
    return f"{function_name}{KEPT_MARK}{signature if any(input_shapes) else ''}"


def kept_call_parts(name: str) -> tuple[str, int] | None:
    """(key, order of the partial derivative) of the name of a kept call's application, else None.

    `f#3'` is the first partial derivative of key `f#3`: its arguments are (k, j, flat arguments),
    j the 0-based argument it differentiates by; order r has r such indices after k."""
    if KEPT_MARK not in name:
        return None
    key = name.rstrip(PARTIAL_MARK)
    return key, len(name) - len(key)


def kept_partial(call, index: int):
    """d call / d (its flat argument `index`): the application of the next-order partial."""
    key, order = kept_call_parts(call.get_name())
    leading = 1 + order  # k, then one index per order already taken
    args = call.args
    return function(key + PARTIAL_MARK * (order + 1))(*args[:leading], se.Integer(index), *args[leading:])


def has_kept_call(expr) -> bool:
    """Whether `expr` applies a kept function (a parameter binding computed by generated code)."""
    return isinstance(expr, se.Basic) and api.any_call(
        expr, lambda node: api.kind(node) == api.CALL and kept_call_parts(node.get_name()) is not None)


def function_name(expr: se.Basic) -> str | None:
    """The name of an uninterpreted function application, else None."""
    return api.call_name(expr)


def _homotopy_calls(expr: se.Basic) -> list:
    """The `homotopy(actual, simplified)` applications in `expr` (any depth)."""
    if not hasattr(expr, "atoms"):
        return []
    return [f for f in expr.atoms(se.Function) if api.is_call(f, "homotopy")]


def has_homotopy(expr: se.Basic) -> bool:
    """Whether `expr` calls `homotopy` (code generation asks this of every residual)."""
    if not hasattr(expr, "atoms"):
        return False
    return api.any_call(expr, lambda node: api.is_call(node, "homotopy"))


def homotopy_simplified(expr: se.Basic) -> se.Basic:
    """`expr` with every `homotopy(actual, simplified)` replaced by `simplified` (Modelica §3.7.4.4).

    The system of these expressions is the start of the initialization's
    continuation s*actual + (1 - s)*simplified (`runtime.initialization`).
    Each pass replaces the outermost calls; a call nested in a simplified
    argument is replaced in the next pass.
    """
    for _ in range(64):  # nesting depth
        calls = _homotopy_calls(expr)
        if not calls:
            break
        expr = expr.xreplace({call: call.args[1] for call in calls})
    return expr


def free_symbols(expr: se.Basic) -> set[se.Symbol]:
    """The symbols `expr` depends on."""
    return set(expr.free_symbols) if hasattr(expr, "free_symbols") else set()


def time_derivative(expr: se.Basic, constants: Iterable[se.Symbol] = ()) -> se.Basic:
    """d/dt of `expr` by the chain rule: sum of d(expr)/dv * der(v), plus d/dt of `time`.

    Symbols in `constants` (parameters, constants) have zero derivative; `time`
    never does, even when listed. `pre(x)` symbols are constant between events.
    A set or frozenset is used as it is (no copy: this runs once per equation).
    """
    fixed = constants if isinstance(constants, (set, frozenset)) else set(constants)
    if hasattr(expr, "args") and api.any_call(expr, lambda node: api.is_call(node, "delay")):
        raise NotDifferentiable("`delay(...)` in it has no time derivative here (the derivative of a delayed "
                                "expression is not recorded)")
    moving = [s for s in sorted(free_symbols(expr), key=lambda s: s.name)
              if not ((s in fixed and s != TIME) or is_pre(s))]
    terms = [partial if symbol == TIME else partial * der(symbol)
             for symbol, partial in zip(moving, partials(expr, moving)) if partial != 0]
    return se.Add(*terms) if terms else se.Integer(0)  # one Add: `+=` would copy the sum per term


TRANSPARENT_FUNCTIONS = {"noEvent": 0, "smooth": 1, "homotopy": 0}
"""Uninterpreted functions that are their argument (by index) for differentiation."""
PIECEWISE_CONSTANT_FUNCTIONS = {"sample", "initial", "terminal", "edge", "change", "integer", "div"}
"""Uninterpreted functions whose value only changes at events: derivative 0."""


class NotDifferentiable(Exception):
    """An expression holds a call that has no symbolic derivative (a non-inlined user function)."""


def differentiate(expr: se.Basic, symbol: se.Symbol) -> se.Basic:
    """d expr / d symbol, with Modelica's non-smooth built-ins handled.

    `abs`, `min`, `max` are differentiated through their `if` form (Modelica
    §3.7.1 defines them so); `sign`, `floor`, `ceil` and event functions have
    derivative 0; `noEvent(e)`, `smooth(n, e)` and `homotopy(e, s)` are `e`.
    """
    if not _has_rewritable_call(expr):
        return collapse_piecewise(expr.diff(symbol))
    rewritten, held = _differentiable_form(expr)
    result = rewritten.diff(symbol)
    return collapse_piecewise(result.xreplace(held) if held else result)


def _kept_chain(call, held: dict):
    """A stand-in for a kept call C = F(k, a) whose derivative is the chain rule
    sum_j dF/da_j * da_j/ds: C0 + sum_j P_j*(a_j - A_j) with C0, P_j, A_j held (derivative 0)
    and restored as C, the partial applications and a_j after differentiating."""
    _, order = kept_call_parts(call.get_name())
    arguments = call.args[1 + order:]
    value = _held(call, held)
    for j, argument in enumerate(arguments):
        if not free_symbols(argument):
            continue
        value += _held(kept_partial(call, j), held) * (argument - _held(argument, held))
    return value


def _held(expr, held: dict):
    placeholder = se.Dummy(f"held{len(held)}")
    held[placeholder] = expr
    return placeholder


def partials(expr: se.Basic, symbols) -> list:
    """`[differentiate(expr, s) for s in symbols]` in time linear in the size of `expr`.

    The calls of `expr` are inspected (and rewritten) once for all symbols: that scan costs
    more than the derivatives themselves. A sum is differentiated term by term, each symbol
    only in the terms that contain it: d(t_1 + ... + t_n)/ds = sum of dt_k/ds over the t_k
    with s free. `expr.diff(s)` walks all n terms per symbol, so the gradient of a flow sum
    over n connectors (a ground node) would cost n^2.
    """
    symbols = list(symbols)
    held: dict = {}
    if _has_rewritable_call(expr):
        expr, held = _differentiable_form(expr)
    results = _sparse_gradient(expr, symbols)
    return [collapse_piecewise(result.xreplace(held) if held else result) for result in results]


def _sparse_gradient(expr: se.Basic, symbols: list) -> list:
    """d expr / d s for each s of `symbols` (no call rewriting), sums term by term."""
    if api.kind(expr) != api.ADD or len(symbols) < 2:
        return [expr.diff(symbol) for symbol in symbols]
    wanted = set(symbols)
    containing: dict = {}
    for term in expr.args:
        for symbol in term.free_symbols & wanted:
            containing.setdefault(symbol, []).append(term)
    return [se.Add(*[term.diff(symbol) for term in containing[symbol]]) if symbol in containing
            else se.Integer(0) for symbol in symbols]


def collapse_piecewise(expr: se.Basic) -> se.Basic:
    """`expr` with every `Piecewise` whose branches are all equal replaced by that value.

    Differentiating `if c then a else b` gives `if c then a' else b'`, which
    symengine keeps even when a' = b' (e.g. both 0); collapsing them keeps
    incidence and solvability decisions exact.
    """
    if not isinstance(expr, se.Basic):
        return expr
    for _ in range(16):  # nested ones collapse from the inside out, one level per pass
        mapping = {}
        for piece in expr.atoms(se.Piecewise):
            values = piece.args[0::2]
            if all(v == values[0] for v in values[1:]):
                mapping[piece] = values[0]
        if not mapping:
            break
        expr = expr.xreplace(mapping)
    return expr


_NON_SMOOTH = frozenset({"abs", "max", "min", "sign", "floor", "ceil", api.CALL})
"""Kinds of calls `differentiate` rewrites before symengine's `diff` (or holds as constants)."""


def _needs_rewrite(function) -> bool:
    return api.kind(function) in _NON_SMOOTH


def _has_rewritable_call(expr) -> bool:
    """`any(_needs_rewrite(f) for f in expr.atoms(se.Function))`, without building `atoms`' sets."""
    return api.any_call(expr, _needs_rewrite)


def _differentiable_form(expr):
    """`expr` with non-smooth calls rewritten; `held` maps placeholders back to constant-derivative calls."""
    held: dict = {}
    for _ in range(64):  # nesting depth; each pass rewrites the outermost calls
        targets = [f for f in expr.atoms(se.Function) if _needs_rewrite(f)]
        if not targets:
            break
        expr = expr.xreplace({f: _rewrite(f, held) for f in targets})
    return expr, {placeholder: call for placeholder, call in held.items()}


def _rewrite(function, held):
    kind = api.kind(function)
    args = function.args
    if kind == "abs":
        return se.Piecewise((args[0], se.Ge(args[0], 0)), (-args[0], True))
    if kind in ("max", "min"):
        result = args[0]
        for other in args[1:]:
            keep = se.Ge(result, other) if kind == "max" else se.Le(result, other)
            result = se.Piecewise((result, keep), (other, True))
        return result
    name = function.get_name() if kind == api.CALL else kind
    if kind == api.CALL and kept_call_parts(name) is not None:
        return _kept_chain(function, held)
    if name == "delay":  # its value is from the past: no dependence on the current unknowns
        return _held(function, held)
    if name in TRANSPARENT_FUNCTIONS:
        return args[TRANSPARENT_FUNCTIONS[name]]
    if kind in ("sign", "floor", "ceil") or name in PIECEWISE_CONSTANT_FUNCTIONS:
        placeholder = se.Dummy(f"held{len(held)}")
        held[placeholder] = function
        return placeholder
    raise NotDifferentiable(f"the function `{name}` has no symbolic derivative")


# ---------------------------------------------------------------- AST -> symengine
#
# `to_symbolic` walks an AST expression and builds symengine values. It never
# evaluates model text as Python: every node kind is mapped explicitly. Values
# are symengine expressions for scalars, numpy object arrays for arrays
# (so slicing, transpose and matrix products follow numpy's rules) and Python
# `str` for strings. Booleans are symengine booleans (relations, And, Or, Not,
# true, false); where a Boolean meets arithmetic it becomes the number 0 or 1
# (`as_number`), and a Boolean *variable* (a symbol holding 0 or 1) used as a
# condition becomes `Ne(b, 0)` (`as_condition`).

import numpy as np  # noqa: E402

from ..lang import ast, limits  # noqa: E402
from ..lang.limits import element_count_text  # noqa: E402
from . import arrays, astutil  # noqa: E402


class SymbolicError(Exception):
    """An expression that cannot be converted; `span` says where (turned into a diagnostic by the caller)."""

    def __init__(self, message: str, span=None, code: str = "EF101") -> None:
        super().__init__(message)
        self.message = message
        self.span = span
        self.code = code


Resolve = Callable[[ast.ComponentRef], object]
"""Maps a component reference to its value: a symbol, a number, an array or a string."""


class Converter:
    """The state of one `to_symbolic` call: the callbacks and the size `end` stands for."""

    def __init__(self, resolve: Resolve, call=None, is_constant=None, end=None, structural=None) -> None:
        self.resolve = resolve
        self.call = call
        self.is_constant = is_constant or (lambda symbol: False)
        self.end = end
        self.structural = structural

    def convert(self, expr: ast.Expr):
        """The value of `expr`; a size mismatch is an EF106 located at the innermost operation."""
        handler = _HANDLERS.get(type(expr))
        if handler is None:
            raise SymbolicError("unsupported expression", expr.span)
        try:
            return handler(self, expr)
        except arrays.ArraySizeError as err:
            raise SymbolicError(str(err), expr.span, "EF106") from None
        except SymbolicError as err:
            if err.span is None:  # raised below the syntax (a value that is no number): here it is
                err.span = expr.span
            raise


def to_symbolic(expr: ast.Expr, resolve: Resolve, *, call=None, is_constant=None, end=None, structural=None):
    """Convert AST `expr` to a symengine value.

    - `resolve(ref)` gives the value of a component reference (a flat-name symbol,
      a number for an evaluated parameter, a numpy array for an array).
    - `call(node, args, named)` handles calls that are not built-ins (user functions);
      without it such a call is an error.
    - `is_constant(symbol)` says which symbols have zero time derivative, for
      `der(expr)` by the chain rule.
    - `end` is the size `end` stands for inside a subscript.
    - `structural(expr)` evaluates an argument that must be known while
      flattening (the sizes of `fill`, `zeros`, `linspace`, ...) with
      parameters replaced by their values; without it those arguments are
      converted like any other.
    """
    return Converter(resolve, call, is_constant, end, structural).convert(expr)


def as_number(value):
    """A Boolean value as 0/1, anything else unchanged (element-wise on arrays); a record is refused."""
    if isinstance(value, np.ndarray):
        return _elementwise(as_number, value)
    _no_record(value, None)
    if isinstance(value, EnumLiteral):
        return se.Integer(value.index)
    if api.is_boolean_atom(value):
        return se.Integer(1 if value == se.true else 0)
    if _is_boolean(value):
        return se.Piecewise((se.Integer(1), value), (se.Integer(0), True))
    return value


def as_condition(value, span=None):
    """A value used as a condition: booleans as they are, a 0/1 expression as `Ne(v, 0)`."""
    if isinstance(value, (bool, np.bool_)):
        return se.true if value else se.false
    if _is_boolean(value):
        return value
    if isinstance(value, se.Basic):
        if value.is_Number:
            return se.true if value != 0 else se.false
        return se.Ne(value, se.Integer(0))
    raise SymbolicError("expected a Boolean condition", span)


def _is_boolean(value) -> bool:
    return api.is_boolean(value)


def _elementwise(fn, *arrays):
    """Apply `fn` element by element (numpy broadcasting), returning an object array."""
    return np.vectorize(fn, otypes=[object])(*arrays)


def number(value):
    """A Python number as a symengine number (integers exact)."""
    if isinstance(value, (bool, np.bool_)):
        return se.true if value else se.false
    if isinstance(value, (int, np.integer)):
        return se.Integer(int(value))
    return se.Float(float(value))


def _number(conv: Converter, node: ast.Number):
    return number(node.value) if node.is_integer else se.Float(float(node.value))


def _string(conv: Converter, node: ast.String):
    return node.value


def _boolean(conv: Converter, node: ast.Boolean):
    return se.true if node.value else se.false


def _end(conv: Converter, node: ast.End):
    if conv.end is None:
        raise SymbolicError("`end` outside of a subscript", node.span)
    return se.Integer(conv.end)


def _ref(conv: Converter, node: ast.ComponentRef):
    if not node.is_global and len(node.parts) == 1 and node.parts[0].name == "time" \
            and not node.parts[0].subscripts:
        return TIME
    return conv.resolve(node)


def _unary(conv: Converter, node: ast.UnaryOp):
    value = conv.convert(node.operand)
    _no_record(value, node.span)
    _no_enum(value, node.span)
    if node.op == "not":
        if isinstance(value, np.ndarray):
            return _elementwise(lambda v: se.Not(as_condition(v)), value)
        return se.Not(as_condition(value, node.span))
    value = as_number(value)
    return -value if node.op == "-" else value


_RELATIONS = {
    "<": se.Lt, "<=": se.Le, ">": se.Gt, ">=": se.Ge, "==": se.Eq, "<>": se.Ne,
}


_CHAINED = frozenset({"+", "-", ".+", ".-", "*", "/", ".*", "./", "and", "or"})
"""Left-associative operators: `a + b + c ...` is a left spine as long as the chain."""


def _binary(conv: Converter, node: ast.BinaryOp):
    """A binary operation; a chain `t1 + t2 - t3 ...` is walked with a loop along its left spine.

    A generated model easily has a sum of thousands of terms: its tree is that deep, and a
    recursive descent would exhaust the stack (the parser's nesting limit does not see chains).
    Operands are still converted left to right.
    """
    spine = [node]
    while isinstance(spine[-1].left, ast.BinaryOp) and spine[-1].left.op in _CHAINED and node.op in _CHAINED:
        spine.append(spine[-1].left)
    value = conv.convert(spine[-1].left)
    for link in reversed(spine):
        value = _apply_binary(link, value, conv.convert(link.right))
    return value


def _apply_binary(node: ast.BinaryOp, left, right):
    """`left op right` for the converted operands of `node`."""
    op = node.op
    _no_record(left, node.span)
    _no_record(right, node.span)
    if isinstance(left, EnumLiteral) or isinstance(right, EnumLiteral):
        if op in ("==", "<>", "<", "<=", ">", ">=") and not isinstance(left, np.ndarray) \
                and not isinstance(right, np.ndarray):
            return _enum_relation(op, left, right, node.span)
        _no_enum(left if isinstance(left, EnumLiteral) else right, node.span)
    if isinstance(left, (str, Text)) or isinstance(right, (str, Text)):
        return _string_operation(op, left, right, node.span)
    if op in ("and", "or"):
        combine = se.And if op == "and" else se.Or
        arrays.check_same_shape(op, left, right, scalar_ok=False)
        return _lift(lambda a, b: combine(as_condition(a), as_condition(b)), left, right)
    if op in _RELATIONS:
        relation = _RELATIONS[op]
        arrays.check_same_shape(op, left, right, scalar_ok=True)
        return _lift(lambda a, b: relation(as_number(a), as_number(b)), left, right)
    left, right = as_number(left), as_number(right)
    if op in ("+", "-", ".+", ".-", ".*", "./", ".^"):
        arrays.check_same_shape(op.lstrip("."), left, right, scalar_ok=op.startswith("."))
    if op in ("+", ".+"):
        return left + right
    if op in ("-", ".-"):
        return left - right
    if op == ".*":
        return left * right
    if op in ("/", "./"):
        if op == "/":
            arrays.divide_check(left, right)
        return _divide(left, right, node.span)
    if op == "*":
        return arrays.multiply(left, right)
    if op in ("^", ".^"):
        return _power(left, right, elementwise=op == ".^", node=node)
    raise SymbolicError(f"unsupported operator `{op}`", node.span)


class RecordValue:
    """The value of a record of class `type_name` while flattening (compiler/records.py): each
    field's value by name, in declaration order. It is no number: arithmetic on it is refused."""

    __slots__ = ("type_name", "fields", "constants", "declared")

    def __init__(self, type_name: str, fields: dict, constants: frozenset = frozenset(),
                 declared: tuple = ()) -> None:
        self.type_name = type_name
        self.fields = fields
        self.constants = constants
        """The fields declared `constant`: readable, but no part of an equation between records."""
        self.declared = declared
        """While a function builds it field by field: every field of the type, in order (else empty)."""


class EnumLiteral:
    """A literal of an enumeration while flattening: `E.two` is ordinal 2 of `E` (MLS 4.8.5). It takes
    part in comparisons with values of its own type, `Integer(e)`, subscripts and bindings of
    variables of type E; as a number (arithmetic, a Real or Integer variable) it is refused."""

    __slots__ = ("type_name", "index", "name")

    def __init__(self, type_name: str, index: int, name: str) -> None:
        self.type_name = type_name
        self.index = index
        self.name = name

    def __int__(self) -> int:  # a subscript `x[E.two]`
        return self.index

    def __float__(self) -> float:
        return float(self.index)

    def __repr__(self) -> str:
        return f"{self.type_name}.{self.name}"


def _enum_relation(op: str, left, right, span):
    """`left op right` where a side is an enumeration literal: both of one enumeration, or a
    literal against a variable (whose type the symbols do not carry); never a number."""
    for value, other in ((left, right), (right, left)):
        if isinstance(value, EnumLiteral):
            if isinstance(other, EnumLiteral) and other.type_name != value.type_name:
                raise SymbolicError(f"`{value!r}` and `{other!r}` are literals of different enumerations",
                                    span, "EF008")
            if not isinstance(other, EnumLiteral) and (isinstance(other, (int, float, np.ndarray))
                                                       or (isinstance(other, se.Basic) and other.is_Number)):
                raise SymbolicError(f"`{value!r}` is an enumeration literal, compared with a number; "
                                    f"compare with `Integer({value!r})` (MLS 4.8.5)", span, "EF008")
    return _RELATIONS[op](se.Integer(int(left)) if isinstance(left, EnumLiteral) else as_number(left),
                          se.Integer(int(right)) if isinstance(right, EnumLiteral) else as_number(right))


def _no_enum(value, span):
    if isinstance(value, EnumLiteral):
        raise SymbolicError(f"`{value!r}` is an enumeration literal, not a number: use `Integer({value!r})` "
                            "(MLS 4.8.5)", span, "EF008")


def _integer_of(node, args):
    """`Integer(e)`: the ordinal of an enumeration value (MLS 4.8.5.2)."""
    _arity(node, args, 1)
    value = args[0]
    if isinstance(value, np.ndarray):
        return _elementwise(lambda v: _integer_of(node, [v]), value)
    if isinstance(value, EnumLiteral):
        return se.Integer(value.index)
    if isinstance(value, se.Basic) and not value.is_Number:
        return value  # a variable of an enumeration type holds its ordinal
    raise SymbolicError("`Integer()` converts an enumeration value to its ordinal; for a number use "
                        "`integer()`", node.span, "EF105")


def _no_record(value, span):
    if isinstance(value, RecordValue):
        raise SymbolicError(f"a record (`{value.type_name}`) is no number: use its fields", span)


class Text:
    """A String whose value is known only at run time (MLS 3.7.1.2): literal pieces and the values
    `String(x, ...)` formats, joined by `+`. Messages of `assert` and `terminate` hold one."""

    __slots__ = ("parts",)

    def __init__(self, parts: tuple) -> None:
        self.parts = parts
        """Each a `str`, or (expression, options) with options the named arguments of String()."""

    @staticmethod
    def join(left, right):
        """`left + right` of strings and Texts; a plain str when nothing is left to format."""
        parts = [p for side in (left, right) for p in (side.parts if isinstance(side, Text) else (side,))]
        merged: list = []
        for part in parts:
            if isinstance(part, str) and merged and isinstance(merged[-1], str):
                merged[-1] += part
            else:
                merged.append(part)
        return Text(tuple(merged))

    def __str__(self) -> str:
        """The message as written, each formatted value as `String(x)`."""
        return "".join(p if isinstance(p, str) else f"{{String({to_modelica(p[0])})}}" for p in self.parts)


def message_value(value):
    """The message of `assert`/`terminate`: a str, or a `Text` with values to format at run time."""
    return value if isinstance(value, Text) else str(value)


STRING_OPTIONS = ("significantDigits", "minimumLength", "leftJustified", "format")
"""The named arguments of String(x, ...) (MLS 3.7.1.2)."""


def string_of(node, args: list, named: dict):
    """`String(x, significantDigits=6, minimumLength=0, leftJustified=true)` or `String(x, format=...)`:
    the text of a number known now, else a `Text` formatted at run time."""
    if len(args) != 1:
        raise SymbolicError("`String` takes one value and named options", node.span, "EF105")
    for name in named:
        if name not in STRING_OPTIONS:
            raise SymbolicError(f"`String` has no option `{name}` (it has {', '.join(STRING_OPTIONS)})",
                                node.span, "EF105")
    value = args[0]
    if isinstance(value, str):
        return value
    options = tuple(sorted((k, v if isinstance(v, str) else as_number(v)) for k, v in named.items()))
    return Text(((as_number(value), options),))


_STRING_RELATIONS = {"==": str.__eq__, "<>": str.__ne__, "<": str.__lt__, "<=": str.__le__, ">": str.__gt__,
                     ">=": str.__ge__}


def _string_operation(op: str, left, right, span):
    """`+` joins two Strings (MLS 3.4); no other arithmetic takes a String."""
    both = isinstance(left, str) and isinstance(right, str)
    if op == "+" and both:
        return left + right
    if op == "+" and all(isinstance(v, (str, Text)) for v in (left, right)):
        return Text.join(left, right)
    if op in _STRING_RELATIONS and both:
        return se.true if _STRING_RELATIONS[op](left, right) else se.false
    raise SymbolicError(f"`{op}` of a String and {'a String' if isinstance(right, str) else 'a number'}: "
                        "use String(x) to turn a number into text", span)


def real_or_error(value, node):
    """`value`, unless it is a constant that is not a real number (`sqrt(-1)`, `log(0)`, `asin(2)`):
    those are outside the domain of the function (MLS §3.7.3) and an error where they are written."""
    if isinstance(value, se.Basic) and not value.free_symbols and not api.is_boolean(value) \
            and not api.is_real_constant(value):
        from ..lang.printer import print_expr

        raise SymbolicError(f"`{print_expr(node)}` is not a real number (it is `{value}`): the argument "
                            "is outside the function's domain", node.span)
    return value


def _lift(fn, left, right):
    if isinstance(left, np.ndarray) or isinstance(right, np.ndarray):
        return _elementwise(fn, left, right)
    return fn(left, right)


def _divide(left, right, span):
    if isinstance(right, se.Basic) and right.is_zero:
        raise SymbolicError("division by zero", span)
    return left / right


def _power(left, right, elementwise: bool, node):
    """`^` and `.^`: of an array operand `^` is the matrix power A^k of a square A and a known
    integer 0 <= k <= MAX_MATRIX_EXPONENT (MLS 10.6.7); element-wise exponentiation is `.^`."""
    span = node.span
    if not elementwise and isinstance(right, np.ndarray):
        raise SymbolicError(f"`^` needs a scalar exponent, got {arrays.shape_text(right)}: use `.^` for "
                            "element-wise exponentiation", span, "EF106")
    if isinstance(left, np.ndarray) and not elementwise:
        exponent = int(right) if api.kind(right) == api.INTEGER else -1
        if left.ndim != 2 or left.shape[0] != left.shape[1] or exponent < 0:
            raise SymbolicError(f"`^` of an array needs a square matrix and a non-negative integer exponent, "
                                f"got {arrays.shape_text(left)} ^ {right}", span, "EF106")
        result = np.identity(left.shape[0], dtype=object) * se.Integer(1)
        for _ in range(_matrix_exponent(right, span)):
            result = np.dot(result, left)
        return result
    if isinstance(left, np.ndarray) or isinstance(right, np.ndarray):
        return _elementwise(lambda a, b: _scalar_power(a, b, node), left, right)
    return _scalar_power(left, right, node)


MAX_EXACT_POWER_BITS = 4096
"""An integer power with a larger result is computed in floating point (2^100000000 exactly is 12 MB)."""


def _scalar_power(base, exponent, node):
    """`base ^ exponent`: exact for integers of moderate size, a real number or an error otherwise."""
    if api.kind(base) == api.INTEGER and api.kind(exponent) == api.INTEGER and base != 0 \
            and abs(int(exponent)) * max(int(abs(base)).bit_length(), 1) > MAX_EXACT_POWER_BITS:
        return _finite_or_error(se.Float(_float_power(float(base), float(exponent))), node)
    try:
        value = real_or_error(base ** exponent, node)
    except (RuntimeError, ZeroDivisionError) as err:  # symengine refusing 0^-1 and the like
        raise SymbolicError(f"`{base}^{exponent}` is not a real number", node.span) from err
    return _finite_or_error(value, node)


def _finite_or_error(value, node):
    """A constant result that no double can hold (`10^400`) is an error where it is written."""
    if isinstance(value, se.Basic) and api.kind(value) in (api.INTEGER, api.RATIONAL, api.FLOAT) \
            and not np.isfinite(float(value)):
        from ..lang.printer import print_expr

        raise SymbolicError(f"`{print_expr(node)}` is too large for a Real (about 1.8e308 at most)", node.span)
    return value


def _float_power(base: float, exponent: float) -> float:
    try:
        return base ** exponent
    except OverflowError:
        return float("inf") if base > 0 or exponent % 2 == 0 else float("-inf")


MAX_MATRIX_EXPONENT = 1024
"""`A^n` multiplies n times (symbolic entries grow with n): larger n is refused."""


def _matrix_exponent(value, span) -> int:
    """The exponent of a matrix power: a non-negative integer known while flattening, not too large."""
    exponent = _to_float(value, span)
    if not float(exponent).is_integer() or not 0 <= exponent <= MAX_MATRIX_EXPONENT:
        raise SymbolicError(f"the exponent of a matrix power must be an integer from 0 to {MAX_MATRIX_EXPONENT}, "
                            f"not {exponent:g}", span)
    return int(exponent)


def _if_expr(conv: Converter, node: ast.IfExpr):
    """`if c1 then a elseif c2 then b else e`: a constant condition picks its branch, else a Piecewise."""
    pieces = []
    for condition_node, value_node in node.branches:
        condition = as_condition(conv.convert(condition_node), condition_node.span)
        if condition == se.false:
            continue
        value = conv.convert(value_node)
        if condition == se.true:
            if not pieces:
                return value
            pieces.append((value, se.true))
            return _piecewise(pieces)
        pieces.append((value, condition))
    otherwise = conv.convert(node.else_value)
    if not pieces:
        return otherwise
    pieces.append((otherwise, se.true))
    return _piecewise(pieces)


def piecewise(pieces):
    """A Piecewise of (value, condition) pairs, element-wise when the values are arrays."""
    return _piecewise(pieces)


def _piecewise(pieces):
    values = [as_number(v) for v, _ in pieces]
    if any(isinstance(v, np.ndarray) for v in values):
        shape = next(v.shape for v in values if isinstance(v, np.ndarray))
        out = np.empty(shape, dtype=object)
        for index in np.ndindex(shape):
            out[index] = _piecewise([(_at(v, index), c) for v, (_, c) in zip(values, pieces)])
        return out
    return se.Piecewise(*[(v, c) for v, (_, c) in zip(values, pieces)])


def _at(value, index):
    return value[index] if isinstance(value, np.ndarray) else value


def _array(conv: Converter, node: ast.ArrayConstructor):
    return arrays.stack([conv.convert(e) for e in node.elements])


MAX_DIMENSIONS = 32
"""Dimensions of an array value (numpy's limit; no model needs more than a few)."""


def _shape_text(shape: tuple) -> str:
    return "scalar" if not shape else "[" + ", ".join(map(str, shape)) + "]"


def _matrix(conv: Converter, node: ast.Matrix):
    """`[a, b; c, d]`: each row concatenated along columns, then the rows along rows (Modelica §10.4.2)."""
    return arrays.matrix_rows([[conv.convert(e) for e in row] for row in node.rows])


def _comprehension(conv: Converter, node: ast.Comprehension):
    """`{e for i in u, j in v}` is `{{e for i in u} for j in v}` (MLS 10.4.1.1): the last iterator
    is the outermost dimension. Each iterator value is substituted into the rest as a literal."""
    return arrays.stack(_iterated(conv, node))


def _iterated(conv: Converter, node: ast.Comprehension) -> list:
    """The values of the comprehension's body over its outermost iterator (inner ones nested)."""
    *inner, outer = node.indices
    elements = []
    for value in iterator_values(conv, outer, node.value):
        literal = astutil.literal(value, outer.span)
        body = astutil.substitute(node.value, outer.name, literal)
        if inner:
            rest = tuple(replace(i, range=astutil.substitute(i.range, outer.name, literal))
                         if i.range is not None else i for i in inner)
            elements.append(_comprehension(conv, ast.Comprehension(body, rest, span=node.span)))
        else:
            elements.append(conv.convert(body))
    return elements


def iterator_values(conv: Converter, index: ast.ForIndex, body) -> list:
    """The values an iterator takes: its range converted (parameters evaluated when it must be
    known), or the range deduced from the subscripts it indexes (`{x[i] for i}`)."""
    if index.range is None:
        return list(range_values(1, 1, _implicit_size(conv, index, body), index.span))
    try:
        values = conv.convert(index.range)
    except SymbolicError:
        if conv.structural is None:
            raise
        values = conv.structural(index.range)
    return list(values.flat) if isinstance(values, np.ndarray) else [values]


def _implicit_size(conv: Converter, index: ast.ForIndex, body) -> int:
    """The size of the dimensions `index` subscripts in `body`; all of them must agree (MLS 10.4.1.1)."""
    sizes = set()
    for ref, dimension in astutil.index_uses(body, index.name):
        value = conv.convert(ref)
        if not isinstance(value, np.ndarray) or value.ndim <= dimension:
            raise SymbolicError(f"`{ref.dotted}` has no dimension {dimension + 1} to take the range of "
                                f"`{index.name}` from", ref.span)
        sizes.add(value.shape[dimension])
    if not sizes:
        raise SymbolicError(f"the iterator `{index.name}` has no range (`in ...`) and indexes no array "
                            "to take one from", index.span)
    if len(sizes) > 1:
        raise SymbolicError(f"the implicit range of `{index.name}` is ambiguous: it indexes dimensions of "
                            f"sizes {', '.join(map(str, sorted(sizes)))}", index.span, "EF106")
    return sizes.pop()


def _output_tuple(conv: Converter, node: ast.OutputTuple):
    raise SymbolicError("an output list `(a, b)` may only stand on the left of `= f(...)` or `:= f(...)`",
                        node.span)


def _bound(conv: Converter, node: astutil.Bound):
    return node.value


def _range(conv: Converter, node: ast.Range):
    start = _to_float(conv.convert(node.start), node.span)
    stop = _to_float(conv.convert(node.stop), node.span)
    step = _to_float(conv.convert(node.step), node.span) if node.step is not None else 1.0
    return range_values(start, step, stop, node.span)


def range_values(start: float, step: float, stop: float, span=None) -> np.ndarray:
    """The elements of `start:step:stop` (Modelica §10.4.2.2), integers when all three are integral."""
    if step == 0:
        raise SymbolicError("range with step 0", span)
    if not all(np.isfinite(v) for v in (start, step, stop)):
        raise SymbolicError(f"the range {_range_text(start, step, stop)} has a bound that is not a finite number",
                            span)
    count = int(np.floor((stop - start) / step + 1e-10)) + 1
    if count > limits.current().elements:
        raise SymbolicError(f"the range {_range_text(start, step, stop)} has {element_count_text(count)} elements; "
                            f"the limit is {element_count_text(limits.current().elements)} "
                            "(MPH_MAX_ELEMENTS or --max-elements raises it)", span, "EI012")
    integral = all(float(v).is_integer() for v in (start, step, stop))
    out = np.empty(max(count, 0), dtype=object)
    for i in range(max(count, 0)):
        value = start + i * step
        out[i] = se.Integer(int(round(value))) if integral else se.Float(value)
    return out


def _range_text(start: float, step: float, stop: float) -> str:
    """`1:100000000` or `0:0.5:2` as the user wrote it (more or less)."""
    def text(value: float) -> str:
        return str(int(value)) if np.isfinite(value) and value.is_integer() and abs(value) < 1e16 else f"{value:g}"
    return f"{text(start)}:{text(stop)}" if step == 1 else f"{text(start)}:{text(step)}:{text(stop)}"


def _to_float(value, span) -> float:
    try:
        return float(value)
    except (TypeError, RuntimeError) as err:
        raise SymbolicError(f"expected a number known while flattening, got `{value}`", span) from err


# ---------------------------------------------------------------- built-in calls

def _finite_floor(x):
    """floor(x), refused for an infinite or NaN constant: symengine's floor of an infinite Float
    raises SIGFPE and ends the process (mod(1, 1e-320) divides by a subnormal)."""
    if isinstance(x, se.Basic) and x.is_Number and x.is_real and not math.isfinite(float(x)):
        raise SymbolicError(f"the value is not a finite number (`{x}`), so it has no floor")
    return se.floor(x)


def _finite_ceiling(x):
    return -_finite_floor(-x)


_MATH_1 = {
    "sin": se.sin, "cos": se.cos, "tan": se.tan, "asin": se.asin, "acos": se.acos,
    "atan": se.atan, "sinh": se.sinh, "cosh": se.cosh, "tanh": se.tanh, "exp": se.exp,
    "log": se.log, "sqrt": se.sqrt, "abs": se.Abs, "sign": se.sign, "floor": _finite_floor,
    "ceil": _finite_ceiling, "integer": _finite_floor,
    "log10": lambda x: se.log(x) / se.log(se.Integer(10)),
}

_OPAQUE = ("noEvent", "smooth", "sample", "edge", "change", "initial", "terminal", "homotopy")
"""Built-ins kept as uninterpreted functions named as in Modelica."""
_OPAQUE_ARITY = {"sample": 2, "smooth": 2, "edge": 1, "change": 1, "initial": 0, "terminal": 0}
"""Their numbers of arguments (MLS 3.7): the event planning reads them positionally."""

BUILTIN_NAMES = frozenset(
    set(_MATH_1) | set(_OPAQUE) | {
        "der", "pre", "min", "max", "mod", "rem", "div", "atan2", "sum", "product", "size",
        "ndims", "ones", "zeros", "fill", "identity", "transpose", "cross", "linspace",
        "scalar", "vector", "matrix", "cat", "diagonal", "outerProduct", "skew", "symmetric", "array",
        "delay", "String", "Integer",
    })
"""Every function name `to_symbolic` knows itself (SPEC §1.4)."""


def _call(conv: Converter, node: ast.Call):
    name = node.func.dotted
    if node.func.is_global or len(node.func.parts) != 1 or name not in BUILTIN_NAMES:
        if conv.call is None:
            raise SymbolicError(f"unknown function `{name}`", node.span, "EN002")
        named = {n.name: conv.convert(n.value) for n in node.named_args}
        return conv.call(node, [conv.convert(a) for a in node.args], named)
    if name in _REDUCTIONS and len(node.args) == 1 and isinstance(node.args[0], ast.Comprehension) \
            and node.args[0].bare:
        return arrays.reduce_elements(name, _iterated(conv, node.args[0]))
    if name == "der":
        return _der(conv, node)
    if name in ("delay", "String"):  # the caller registers the delayed expression / keeps the text
        return _with_caller(conv, node, name)
    if name == "homotopy":
        return _homotopy(conv, node)
    args = [conv.convert(a) for a in node.args]
    if name in _MATH_1:
        _arity(node, args, 1)
        fn = _MATH_1[name]
        if isinstance(args[0], np.ndarray):
            return _elementwise(lambda a: real_or_error(fn(as_number(a)), node), args[0])
        return real_or_error(fn(as_number(args[0])), node)
    if name == "noEvent":
        _arity(node, args, 1)
        return _no_event(args[0])
    if name == "sample" and len(args) == 2 and api.is_number(args[1]) and not float(args[1]) > 0:
        raise SymbolicError(f"the interval of `sample` must be positive, not {float(args[1]):g}", node.span)
    if name in _OPAQUE:
        _arity(node, args, _OPAQUE_ARITY.get(name, len(args)))
        return function(name)(*[as_number(a) for a in args])
    if conv.structural is not None and name in _SIZE_ARGUMENTS:
        first = _SIZE_ARGUMENTS[name]
        args = args[:first] + [conv.structural(a) for a in node.args[first:]]
    elif conv.structural is not None and name == "cat" and args:
        args = [conv.structural(node.args[0])] + args[1:]
    return _ARRAY_AND_BINARY[name](node, args)


_SIZE_ARGUMENTS = {"fill": 1, "ones": 0, "zeros": 0, "identity": 0, "linspace": 2, "size": 1}
_REDUCTIONS = ("sum", "product", "min", "max")
"""Built-ins that take an iterator argument, `sum(e for i in r)` (MLS 10.3.4.1)."""
"""Built-ins whose arguments from this position on are sizes, known while flattening."""


def _with_caller(conv: Converter, node: ast.Call, name: str):
    """`delay(e, d[, dmax])` needs the flattening to keep e; `String(x, ...)` formats a known number
    now and is run-time text (`Text`) otherwise."""
    args = [conv.convert(a) for a in node.args]
    named = {n.name: conv.convert(n.value) for n in node.named_args}
    if name == "String":
        return string_of(node, args, named)
    if conv.call is None:
        raise SymbolicError("`delay` is only allowed in equations", node.span)
    return conv.call(node, args, named)


def _arity(node: ast.Call, args: list, count: int) -> None:
    if len(args) != count:
        raise SymbolicError(
            f"`{node.func.dotted}` takes {count} argument(s), got {len(args)}", node.span)


def _der(conv: Converter, node: ast.Call):
    """`der(x)` is the derivative symbol of x; `der(expr)` the chain rule over its symbols."""
    if len(node.args) != 1:
        raise SymbolicError("`der` takes one argument", node.span)
    value = conv.convert(node.args[0])
    return _der_value(conv, value, node.span)


def _der_value(conv: Converter, value, span):
    if isinstance(value, np.ndarray):
        return _elementwise(lambda v: _der_value(conv, v, span), value)
    if api.is_symbol(value):
        return se.Integer(0) if conv.is_constant(value) else der(value)
    if isinstance(value, se.Basic):
        constants = [s for s in free_symbols(value) if conv.is_constant(s)]
        return time_derivative(value, constants)
    raise SymbolicError("`der` of a non-numeric value", span)


def _homotopy(conv: Converter, node: ast.Call):
    named = {a.name: conv.convert(a.value) for a in node.named_args}
    positional = [conv.convert(a) for a in node.args]
    actual = positional[0] if positional else named.get("actual")
    simplified = positional[1] if len(positional) > 1 else named.get("simplified", actual)
    if actual is None:
        raise SymbolicError("`homotopy` needs `actual`", node.span)
    return function("homotopy")(as_number(actual), as_number(simplified))


def _no_event(value):
    """noEvent(relation) wraps the relation's operands, so the result stays a Boolean (usable in a Piecewise)."""
    if isinstance(value, np.ndarray):
        return _elementwise(_no_event, value)
    kind = api.kind(value)
    if kind in api.RELATIONS:
        wrap = function("noEvent")
        return api.relation_class(kind)(wrap(value.args[0]), wrap(value.args[1]))
    if kind in api.LOGIC:
        return {api.AND: se.And, api.OR: se.Or, api.NOT: se.Not}[kind](*[_no_event(a) for a in value.args])
    if kind in api.BOOLEAN_ATOMS or kind in api.NUMBERS:
        return value
    return function("noEvent")(as_number(value))


def pre_value(value, span=None):
    """`pre` of a symbol (element-wise on arrays)."""
    if isinstance(value, np.ndarray):
        return _elementwise(lambda v: pre_value(v, span), value)
    if api.is_symbol(value):
        return pre(value)
    if isinstance(value, se.Basic) and value.is_Number:
        return value
    raise SymbolicError("`pre` needs a variable", span)


def _mod(x, y):
    return x - _finite_floor(x / y) * y


def _div(x, y):
    quotient = x / y
    return se.sign(quotient) * _finite_floor(se.Abs(quotient))


def _binary_math(fn, divides: bool = False):
    def apply(node, args):
        _arity(node, args, 2)

        def checked(a, b):
            a, b = as_number(a), as_number(b)
            if divides and api.is_number(b) and b == 0:
                raise SymbolicError(f"`{node.func.dotted}` by zero", node.span)
            return real_or_error(fn(a, b), node)
        return _lift(checked, args[0], args[1])
    return apply


def _min_max(fn):
    def apply(node, args):
        if len(args) == 1 and isinstance(args[0], np.ndarray):
            return arrays.reduce_elements(node.func.dotted, list(args[0].flat))
        _arity(node, args, 2)
        return _lift(lambda a, b: fn(as_number(a), as_number(b)), args[0], args[1])
    return apply


def _array_arg(node, args, index=0) -> np.ndarray:
    if len(args) <= index or not isinstance(args[index], np.ndarray):
        raise SymbolicError(f"`{node.func.dotted}` needs an array argument", node.span)
    return args[index]


def _int_arg(node, value) -> int:
    try:
        as_float = float(value)
    except (TypeError, RuntimeError) as err:
        raise SymbolicError(f"`{node.func.dotted}` needs integer arguments known while flattening",
                            node.span) from err
    if not as_float.is_integer():
        raise SymbolicError(f"`{node.func.dotted}` needs integer arguments, not {as_float:g}", node.span)
    return int(as_float)


def _size_args(node, values, least: int = 0) -> tuple[int, ...]:
    """Array sizes given to `fill`, `zeros`, `ones`, `identity`, `linspace`: integers >= `least`,
    whose product stays within the element limit."""
    sizes = tuple(_int_arg(node, v) for v in values)
    if any(size < least for size in sizes):
        raise SymbolicError(f"`{node.func.dotted}` needs sizes of at least {least}, got "
                            + ", ".join(map(str, sizes)), node.span, "EI004")
    count, most = int(np.prod([float(n) for n in sizes])) if sizes else 1, limits.current().elements
    if count > most:
        raise SymbolicError(f"`{node.func.dotted}` would build {element_count_text(count)} elements; the limit "
                            f"is {element_count_text(most)} (MPH_MAX_ELEMENTS or --max-elements raises it)",
                            node.span, "EI012")
    return sizes


def _sum(node, args):
    array = _array_arg(node, args)
    return sum(array.flat, se.Integer(0))


def _product(node, args):
    array = _array_arg(node, args)
    result = se.Integer(1)
    for element in array.flat:
        result = result * element
    return result


def _size(node, args):
    if not isinstance(args[0], np.ndarray):
        raise SymbolicError("`size` needs an array", node.span)
    shape = args[0].shape
    if len(args) == 2:
        dimension = _int_arg(node, args[1])
        if not 1 <= dimension <= len(shape):
            raise SymbolicError(f"`size(A, {dimension})` of {arrays.shape_text(args[0])}: the dimension must be "
                                f"between 1 and {len(shape)} (MLS 10.3.1)", node.span, "EF106")
        return se.Integer(shape[dimension - 1])
    out = np.empty(len(shape), dtype=object)
    for i, n in enumerate(shape):
        out[i] = se.Integer(n)
    return out


def _filled(shape, value):
    out = np.empty(shape, dtype=object)
    out.fill(value)
    return out


def _fill(node, args):
    """fill(s, n1, n2, ...): the n1 x n2 x ... array of s; of an array s, n1 x ... x size(s) (MLS 10.3.3)."""
    if len(args) < 2:
        raise SymbolicError("`fill` needs a value and at least one size", node.span)
    shape = _size_args(node, args[1:])  # bounded: fill(0, 10^9) is refused, not allocated
    value = args[0]
    if not isinstance(value, np.ndarray):
        return _filled(shape, value)
    out = np.empty(shape + value.shape, dtype=object)
    out[...] = value
    return out


def _identity(node, args):
    _arity(node, args, 1)
    n = _size_args(node, [args[0], args[0]])[0]
    out = _filled((n, n), se.Integer(0))
    for i in range(n):
        out[i, i] = se.Integer(1)
    return out


def _linspace(node, args):
    _arity(node, args, 3)
    n = _size_args(node, [args[2]], least=2)[0]
    out = np.empty(n, dtype=object)
    for i in range(n):
        out[i] = args[0] + (args[1] - args[0]) * se.Integer(i) / se.Integer(max(n - 1, 1))
    return out


_ARRAY_AND_BINARY = {
    "pre": lambda node, args: pre_value(args[0], node.span),
    "Integer": _integer_of,
    "min": _min_max(se.Min), "max": _min_max(se.Max),
    "mod": _binary_math(_mod, True), "rem": _binary_math(lambda x, y: x - _div(x, y) * y, True),
    "div": _binary_math(_div, True), "atan2": _binary_math(se.atan2),
    "sum": _sum, "product": _product, "size": _size,
    "ndims": lambda node, args: se.Integer(np.ndim(args[0])),
    "ones": lambda node, args: _filled(_size_args(node, args), se.Integer(1)),
    "zeros": lambda node, args: _filled(_size_args(node, args), se.Integer(0)),
    "fill": _fill, "identity": _identity,
    "transpose": lambda node, args: arrays.transpose(_one(node, args)),
    "cross": lambda node, args: arrays.cross(*_exactly(node, args, 2)),
    "linspace": _linspace, "scalar": lambda node, args: arrays.scalar(_one(node, args)),
    "vector": lambda node, args: arrays.vector(_one(node, args)),
    "matrix": lambda node, args: arrays.matrix(_one(node, args)),
    "cat": lambda node, args: arrays.cat(_int_arg(node, args[0]) if args else 0, args[1:]),
    "diagonal": lambda node, args: arrays.diagonal(_one(node, args)),
    "outerProduct": lambda node, args: arrays.outer_product(*_exactly(node, args, 2)),
    "skew": lambda node, args: arrays.skew(_one(node, args)),
    "symmetric": lambda node, args: arrays.symmetric(_one(node, args)),
    "array": lambda node, args: arrays.stack(args),
}


def _exactly(node, args, count: int) -> list:
    _arity(node, args, count)
    return args


def _one(node, args):
    return _exactly(node, args, 1)[0]


_HANDLERS = {
    ast.Number: _number, ast.String: _string, ast.Boolean: _boolean, ast.End: _end,
    ast.ComponentRef: _ref, ast.UnaryOp: _unary, ast.BinaryOp: _binary, ast.IfExpr: _if_expr,
    ast.Call: _call, ast.ArrayConstructor: _array, ast.Matrix: _matrix, ast.Range: _range,
    ast.Comprehension: _comprehension, ast.OutputTuple: _output_tuple, astutil.Bound: _bound,
}


# ---------------------------------------------------------------- printing in Modelica syntax

_PREC_OR, _PREC_AND, _PREC_NOT, _PREC_REL, _PREC_ADD, _PREC_MUL, _PREC_POW, _PREC_ATOM = range(1, 9)

_REL_TEXT = {api.LT: "<", api.LE: "<=", api.EQ: "==", api.NE: "<>"}

_CONSTANT_TEXT = {api.PI: "Modelica.Constants.pi", api.E: "exp(1)", api.INFINITY: "Modelica.Constants.inf",
                  api.NEGATIVE_INFINITY: "-Modelica.Constants.inf"}


def to_modelica(expr) -> str:
    """`expr` in Modelica syntax with a canonical term order (independent of how it was built)."""
    return _print(expr)[0]


def _print(expr) -> tuple[str, int]:
    """(text, precedence) of `expr`."""
    if isinstance(expr, str):
        return '"' + expr + '"', _PREC_ATOM
    if isinstance(expr, np.ndarray):
        return "{" + ", ".join(_print(e)[0] for e in expr) + "}", _PREC_ATOM
    if isinstance(expr, (bool, np.bool_)):
        return ("true" if expr else "false"), _PREC_ATOM
    if not isinstance(expr, se.Basic):
        return str(expr), _PREC_ATOM
    kind = api.kind(expr)
    if kind in api.BOOLEAN_ATOMS:
        return kind, _PREC_ATOM
    if kind == api.SYMBOL or kind == api.DUMMY:
        return expr.name, _PREC_ATOM
    if kind in _CONSTANT_TEXT:
        return _CONSTANT_TEXT[kind], _PREC_ATOM if kind != api.NEGATIVE_INFINITY else _PREC_ADD
    if kind in api.NUMBERS:
        return _print_number(expr)
    printer = _PRINTERS.get(kind)
    if printer is not None:
        return printer(expr)
    if kind in _REL_TEXT:
        left, right = expr.args
        return f"{_wrap(left, _PREC_REL + 1)} {_REL_TEXT[kind]} {_wrap(right, _PREC_REL + 1)}", _PREC_REL
    if kind == api.CALL and kept_call_parts(expr.get_name()) is not None:
        return _print_kept(expr), _PREC_ATOM
    if kind == api.CALL or kind in api.MATH_FUNCTIONS:
        fname = expr.get_name() if kind == api.CALL else kind
        return f"{fname}({', '.join(_print(a)[0] for a in expr.args)})", _PREC_ATOM
    return str(expr), _PREC_ATOM


def _print_kept(expr) -> str:
    """`f(a, b)` for output element 1 of a kept call, `f(a, b)[k]` for element k of the flattened
    outputs; a partial derivative as `pder(f(a, b), j)` by its flat argument j (1-based)."""
    key, order = kept_call_parts(expr.get_name())
    args = expr.args
    text = f"{key.split(KEPT_MARK)[0]}({', '.join(_print(a)[0] for a in args[1 + order:])})"
    element = int(args[0])
    if element:
        text += f"[{element + 1}]"
    for j in args[1:1 + order]:
        text = f"pder({text}, {int(j) + 1})"
    return text


def _print_number(expr) -> tuple[str, int]:
    if api.kind(expr) not in api.REAL_NUMBERS:  # zoo, nan, I: only in messages about them
        return f"({expr})", _PREC_ATOM
    if expr.is_Integer:
        value = int(expr)
        return str(value), _PREC_ATOM if value >= 0 else _PREC_ADD
    if expr.is_Rational:
        num, den = (int(v) for v in expr.get_num_den())
        return f"{num}/{den}", _PREC_MUL if num >= 0 else _PREC_ADD
    value = float(expr)
    text = repr(value)
    return text, _PREC_ATOM if value >= 0 else _PREC_ADD


def _wrap(expr, minimum: int) -> str:
    text, prec = _print(expr)
    return f"({text})" if prec < minimum else text


def _is_negative_term(term) -> bool:
    if term.is_Number:
        return _negative_number(term)
    if api.kind(term) == api.MUL:
        return _negative_number(term.args[0])
    return False


def _negative_number(expr) -> bool:
    """Whether `expr` is a real number below 0 (never asks `float` of zoo or a complex number)."""
    return api.kind(expr) in api.REAL_NUMBERS and float(expr) < 0


def _print_add(expr) -> tuple[str, int]:
    terms = sorted(expr.args, key=lambda t: (_is_negative_term(t), t.is_Number, _print(t)[0].lstrip("-")))
    text = ""
    for position, term in enumerate(terms):
        if _is_negative_term(term):
            magnitude = _wrap(-term, _PREC_ADD + 1)
            text += f" - {magnitude}" if position else f"-{magnitude}"
        else:
            part = _wrap(term, _PREC_ADD)
            text += f" + {part}" if position else part
    return text, _PREC_ADD


def _print_mul(expr) -> tuple[str, int]:
    numerator, denominator = [], []
    sign = ""
    for factor in expr.args:
        if factor.is_Number:
            if _negative_number(factor):
                sign, factor = "-", -factor
            if factor == 1:
                continue
            if factor.is_Rational and not factor.is_Integer:
                num, den = factor.get_num_den()
                if num != 1:
                    numerator.append(num)
                denominator.append(den)
                continue
            numerator.append(factor)
        elif api.kind(factor) == api.POW and _negative_number(factor.args[1]):
            base, exponent = factor.args
            denominator.append(base if exponent == -1 else se.Pow(base, -exponent))
        else:
            numerator.append(factor)
    key = lambda f: (not f.is_Number, _print(f)[0])  # noqa: E731 - the coefficient first, then by name
    num_text = "*".join(_wrap(f, _PREC_MUL) for f in sorted(numerator, key=key)) or "1"
    if denominator:
        den = sorted(denominator, key=key)
        den_text = _wrap(den[0], _PREC_POW) if len(den) == 1 else "(" + "*".join(
            _wrap(f, _PREC_MUL) for f in den) + ")"
        num_text = f"{num_text}/{den_text}"
    return sign + num_text, _PREC_ADD if sign else _PREC_MUL


def _print_pow(expr) -> tuple[str, int]:
    base, exponent = expr.args
    if base == se.E:
        return f"exp({_print(exponent)[0]})", _PREC_ATOM
    if exponent == se.Rational(1, 2):
        return f"sqrt({_print(base)[0]})", _PREC_ATOM
    if _negative_number(exponent):
        return f"1/{_wrap(se.Pow(base, -exponent), _PREC_POW)}", _PREC_MUL
    return f"{_wrap(base, _PREC_POW + 1)}^{_wrap(exponent, _PREC_POW + 1)}", _PREC_POW


def _print_piecewise(expr) -> tuple[str, int]:
    args = expr.args
    pairs = [(args[i], args[i + 1]) for i in range(0, len(args), 2)]
    text = ""
    for position, (value, condition) in enumerate(pairs):
        if condition == se.true and position:
            text += f" else {_print(value)[0]}"
            return text, _PREC_OR - 1
        text += f"{'if' if position == 0 else ' elseif'} {_print(condition)[0]} then {_print(value)[0]}"
    return text + " else 0", _PREC_OR - 1


def _print_logic(expr) -> tuple[str, int]:
    kind = api.kind(expr)
    if kind == api.NOT:
        return f"not {_wrap(expr.args[0], _PREC_NOT)}", _PREC_NOT
    op, prec = (" and ", _PREC_AND) if kind == api.AND else (" or ", _PREC_OR)
    parts = sorted(_wrap(a, prec + 1) for a in expr.args)
    return op.join(parts), prec


_PRINTERS = {
    api.ADD: _print_add, api.MUL: _print_mul, api.POW: _print_pow, api.PIECEWISE: _print_piecewise,
    api.AND: _print_logic, api.OR: _print_logic, api.NOT: _print_logic,
}
