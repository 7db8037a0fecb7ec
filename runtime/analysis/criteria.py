"""Criteria: numbers computed from a simulation result, in a small declared vocabulary.

A criterion is an expression such as `max(c.v) / final(c.v)` or `integral(mass.s^2, 0, 2)`:

- signals: variable names as in the result (`c.v`, `mass[2].s`, `'der(x)'` quoted), `time`,
  combined pointwise with `+ - * / ^` and `abs sqrt exp log sin cos tanh`;
- reductions of a signal to a number: `rms mean min max integral` over an optional window
  [t0, t1], `final initial`, `at(x, t)`, `overshoot(x)` (percent of the step),
  `settling_time(x[, tol])`;
- numbers combine with the same operators.

The text is parsed by a small recursive-descent parser into frozen nodes (never evaluated
as Python). Each node evaluates to a value and, when the source gives sensitivities, its
gradient with respect to the parameters (forward mode: every rule below is the derivative
of the rule that computes the value), so criteria get exact gradients from
`runtime.analysis.sensitivity`.

Integrals use the trapezoidal rule on the output grid (error O(dt^2) for smooth signals);
windows are cut at t0 and t1 with linear interpolation; `min`/`max` take the extreme grid
value (its gradient is the sensitivity at that time, Danskin's theorem).
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from typing import Callable

import numpy as np

REDUCTIONS = ("rms", "mean", "min", "max", "integral", "final", "initial", "at", "overshoot", "settling_time")
POINTWISE = ("abs", "sqrt", "exp", "log", "sin", "cos", "tanh")
WINDOWED = ("rms", "mean", "min", "max", "integral")  # (x[, t0, t1])
SETTLING_TOL = 0.02  # default band of settling_time: 2 % of the step


class CriterionError(ValueError):
    """A criterion that cannot be parsed or does not fit the model (a usage error)."""


# ---- nodes ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Node:
    """Base of the expression nodes; `col` is the 1-based column in the criterion text."""

    col: int


@dataclass(frozen=True)
class Number(Node):
    value: float


@dataclass(frozen=True)
class Variable(Node):
    name: str


@dataclass(frozen=True)
class Unary(Node):
    op: str
    """'-' or a pointwise function name."""
    arg: Node


@dataclass(frozen=True)
class Binary(Node):
    op: str
    """One of + - * / ^."""
    left: Node
    right: Node


@dataclass(frozen=True)
class Reduction(Node):
    fn: str
    signal: Node
    args: tuple
    """Constant numbers after the signal (window bounds, a time, a tolerance)."""


def is_signal(node: Node) -> bool:
    """Whether `node` is a function of time (a variable inside no reduction)."""
    if isinstance(node, Variable):
        return True
    if isinstance(node, Unary):
        return is_signal(node.arg)
    if isinstance(node, Binary):
        return is_signal(node.left) or is_signal(node.right)
    return False


def variables(node: Node) -> set[str]:
    """Names of the variables a node reads (`time` excluded)."""
    if isinstance(node, Variable):
        return set() if node.name == "time" else {node.name}
    if isinstance(node, Unary):
        return variables(node.arg)
    if isinstance(node, Binary):
        return variables(node.left) | variables(node.right)
    if isinstance(node, Reduction):
        return variables(node.signal)
    return set()


def to_text(node: Node) -> str:
    """The criterion as text (fully parenthesised where precedence needs it)."""
    if isinstance(node, Number):
        return f"{node.value:g}"
    if isinstance(node, Variable):
        return node.name if _NAME_RE.fullmatch(node.name) else f"'{node.name}'"
    if isinstance(node, Unary):
        return f"-({to_text(node.arg)})" if node.op == "-" else f"{node.op}({to_text(node.arg)})"
    if isinstance(node, Binary):
        return f"({to_text(node.left)} {node.op} {to_text(node.right)})"
    args = "".join(f", {a:g}" for a in node.args)
    return f"{node.fn}({to_text(node.signal)}{args})"


# ---- parser --------------------------------------------------------------------------------------
_NAME_RE = re.compile(r"[A-Za-z_]\w*(\[\s*\d+(\s*,\s*\d+)*\s*\])?(\.[A-Za-z_]\w*(\[\s*\d+(\s*,\s*\d+)*\s*\])?)*")
_TOKEN_RE = re.compile(r"\s*(?:(?P<number>(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)|(?P<name>" + _NAME_RE.pattern +
                       r")|(?P<quoted>'[^']*')|(?P<op>\*\*|[-+*/^(),]))")


def _tokens(text: str) -> list[tuple[str, str, int]]:
    """(kind, text, column) tokens, ending with ('end', '', column)."""
    tokens, pos = [], 0
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        match = _TOKEN_RE.match(text, pos)
        if match is None:
            col = pos + len(text[pos:]) - len(text[pos:].lstrip()) + 1
            raise CriterionError(f"criterion `{text}`: unexpected `{text[col - 1]}` at column {col}")
        kind = match.lastgroup
        value = match.group(kind)
        tokens.append((kind, value, match.start(kind) + 1))
        pos = match.end()
    tokens.append(("end", "", len(text) + 1))
    return tokens


class _Parser:
    """Recursive descent: sum := term (('+'|'-') term)*; term := unary (('*'|'/') unary)*;
    unary := '-' unary | power; power := primary ('^' unary)?; primary := number | name | call | '(' sum ')'."""

    def __init__(self, text: str):
        self.text = text
        self.tokens = _tokens(text)
        self.pos = 0

    def error(self, message: str, col: int) -> CriterionError:
        return CriterionError(f"criterion `{self.text}`: {message} at column {col}")

    def peek(self) -> tuple[str, str, int]:
        return self.tokens[self.pos]

    def take(self, value: str | None = None) -> tuple[str, str, int]:
        token = self.tokens[self.pos]
        if value is not None and token[1] != value:
            found = f"`{token[1]}`" if token[0] != "end" else "the end"
            raise self.error(f"expected `{value}`, found {found}", token[2])
        self.pos += 1
        return token

    def parse(self) -> Node:
        node = self.sum()
        kind, value, col = self.peek()
        if kind != "end":
            raise self.error(f"unexpected `{value}`", col)
        return node

    def sum(self) -> Node:
        node = self.term()
        while self.peek()[1] in ("+", "-"):
            _, op, col = self.take()
            node = Binary(col, op, node, self.term())
        return node

    def term(self) -> Node:
        node = self.unary()
        while self.peek()[1] in ("*", "/"):
            _, op, col = self.take()
            node = Binary(col, op, node, self.unary())
        return node

    def unary(self) -> Node:
        if self.peek()[1] in ("-", "+"):
            _, op, col = self.take()
            arg = self.unary()
            return Unary(col, "-", arg) if op == "-" else arg
        return self.power()

    def power(self) -> Node:
        node = self.primary()
        if self.peek()[1] in ("^", "**"):
            _, _, col = self.take()
            node = Binary(col, "^", node, self.unary())
        return node

    def primary(self) -> Node:
        kind, value, col = self.take()
        if kind == "number":
            return Number(col, float(value))
        if kind == "quoted":
            return Variable(col, value[1:-1])
        if kind == "name":
            if self.peek()[1] == "(":
                return self.call(value, col)
            return Variable(col, re.sub(r"\s+", "", value))
        if value == "(":
            node = self.sum()
            self.take(")")
            return node
        raise self.error("expected a number, a name or `(`" if kind != "end" else "unexpected end", col)

    def call(self, fn: str, col: int) -> Node:
        self.take("(")
        args = [self.sum()]
        while self.peek()[1] == ",":
            self.take()
            args.append(self.sum())
        self.take(")")
        if fn in POINTWISE:
            if len(args) != 1:
                raise self.error(f"`{fn}` takes one argument, got {len(args)}", col)
            return Unary(col, fn, args[0])
        if fn not in REDUCTIONS:
            close = difflib.get_close_matches(fn, REDUCTIONS + POINTWISE, n=1)
            hint = f"; did you mean `{close[0]}`?" if close else f" (known: {', '.join(REDUCTIONS + POINTWISE)})"
            raise self.error(f"unknown function `{fn}`{hint}", col)
        return Reduction(col, fn, args[0], tuple(self.constant(fn, a) for a in args[1:]))

    def constant(self, fn: str, node: Node) -> float:
        """The value of an argument that must be a number (a window bound, a time, a tolerance)."""
        if variables(node) or is_signal(node) or isinstance(node, Reduction):
            raise self.error(f"the arguments of `{fn}` after the first must be numbers", node.col)
        return float(evaluate_node(node, None)[0])  # numbers only: no source is read


def _check_arity(node: Reduction, text: str) -> None:
    counts = {"final": (0, 0), "initial": (0, 0), "at": (1, 1), "overshoot": (0, 0), "settling_time": (0, 1)}
    lo, hi = counts.get(node.fn, (0, 2))
    if not lo <= len(node.args) <= hi or (node.fn in WINDOWED and len(node.args) == 1):
        usage = {"at": "at(x, t)", "settling_time": "settling_time(x[, tol])"}.get(
            node.fn, f"{node.fn}(x)" if hi == 0 else f"{node.fn}(x[, t0, t1])")
        raise CriterionError(f"criterion `{text}`: `{node.fn}` is used as {usage} (column {node.col})")
    if node.fn in WINDOWED and len(node.args) == 2 and node.args[0] >= node.args[1]:
        raise CriterionError(f"criterion `{text}`: the window of `{node.fn}` must have t0 < t1, "
                             f"got [{node.args[0]:g}, {node.args[1]:g}] (column {node.col})")


def _walk(node: Node):
    yield node
    for child in (getattr(node, "arg", None), getattr(node, "left", None), getattr(node, "right", None),
                  getattr(node, "signal", None)):
        if child is not None:
            yield from _walk(child)


# ---- the public object ---------------------------------------------------------------------------
class Criterion:
    """A parsed criterion: `criterion(result) -> float`; combine with + - * / and numbers."""

    def __init__(self, node: Node, text: str | None = None):
        self.node = node
        self.text = text if text is not None else to_text(node)

    def __call__(self, result) -> float:
        return float(evaluate_node(self.node, result)[0])

    def value_and_gradient(self, source) -> tuple[float, np.ndarray]:
        """The value and its gradient with respect to the parameters of `source`
        (a `runtime.analysis.sensitivity.Sensitivities`)."""
        value, grad = evaluate_node(self.node, source)
        return float(value), np.zeros(source.n_params) if grad is None else np.asarray(grad, float)

    @property
    def variables(self) -> set[str]:
        return variables(self.node)

    def check(self, names) -> None:
        """Raise CriterionError when the criterion reads a name not in `names`."""
        known = set(names) | {"time"}
        for node in _walk(self.node):
            if isinstance(node, Variable) and node.name not in known:
                close = difflib.get_close_matches(node.name, sorted(known), n=1)
                hint = f"; did you mean `{close[0]}`?" if close else ""
                raise CriterionError(f"criterion `{self.text}`: the model has no variable `{node.name}` "
                                     f"(column {node.col}){hint}")

    def _combine(self, other, op: str, reverse: bool = False) -> "Criterion":
        other_node = other.node if isinstance(other, Criterion) else Number(0, float(other))
        left, right = (other_node, self.node) if reverse else (self.node, other_node)
        return Criterion(Binary(0, op, left, right))

    def __add__(self, other):
        return self._combine(other, "+")

    def __radd__(self, other):
        return self._combine(other, "+", True)

    def __sub__(self, other):
        return self._combine(other, "-")

    def __rsub__(self, other):
        return self._combine(other, "-", True)

    def __mul__(self, other):
        return self._combine(other, "*")

    def __rmul__(self, other):
        return self._combine(other, "*", True)

    def __truediv__(self, other):
        return self._combine(other, "/")

    def __rtruediv__(self, other):
        return self._combine(other, "/", True)

    def __pow__(self, other):
        return self._combine(other, "^")

    def __neg__(self):
        return Criterion(Unary(0, "-", self.node))

    def __repr__(self) -> str:
        return f"Criterion({self.text!r})"

    def __reduce__(self):  # pickled as its text: small, and the same on every worker
        return (parse, (self.text,))


def parse(text: str) -> Criterion:
    """Parse a criterion; CriterionError (with the column) when it is not one."""
    if not isinstance(text, str) or not text.strip():
        raise CriterionError(f"a criterion must be a non-empty text, got {text!r}")
    node = _Parser(text).parse()
    for sub in _walk(node):
        if isinstance(sub, Reduction):
            _check_arity(sub, text)
            if any(isinstance(inner, Reduction) for inner in _walk(sub.signal)):
                raise CriterionError(f"criterion `{text}`: `{sub.fn}` needs a signal, not a reduced number "
                                     f"(column {sub.col})")
    if is_signal(node):
        raise CriterionError(f"criterion `{text}` is a signal, not a number: reduce it, "
                             f"e.g. max({text}), final({text}) or integral({text})")
    return Criterion(node, text)


def criterion(spec) -> Callable:
    """A criterion from text, a Criterion, or any callable f(result) -> float (kept as it is)."""
    if isinstance(spec, str):
        return parse(spec)
    if callable(spec):
        return spec
    raise CriterionError(f"a criterion is a text or a callable f(result) -> float, got {type(spec).__name__}")


def criteria_map(specs) -> dict[str, Callable]:
    """{name: criterion} from a dict, a list of texts (named by themselves) or one text."""
    if specs is None:
        return {}
    if isinstance(specs, (str, Criterion)) or callable(specs):
        specs = [specs]
    if isinstance(specs, dict):
        return {str(name): criterion(spec) for name, spec in specs.items()}
    named = {}
    for spec in specs:
        item = criterion(spec)
        named[getattr(item, "text", None) or getattr(spec, "__name__", f"criterion{len(named)}")] = item
    return named


def check_all(criteria: dict, names) -> None:
    """CriterionError for the first parsed criterion that reads a name not in `names`."""
    for item in criteria.values():
        if isinstance(item, Criterion):
            item.check(names)


def evaluate_all(criteria: dict, result) -> dict[str, float]:
    """{name: value}; NaN for every criterion of a failed run (a terminated one has its values)."""
    if getattr(result, "status", "success") == "failed":
        return {name: math.nan for name in criteria}
    return {name: float(item(result)) for name, item in criteria.items()}


# ---- the vocabulary as functions (mphlang.criteria.rms("c.v", 0, 1)) --------------------------------
def _reduction(fn: str, signal, *args) -> Criterion:
    text = f"{fn}({to_text(_signal_node(signal))}{''.join(f', {float(a)!r}' for a in args)})"
    return parse(text)


def _signal_node(signal) -> Node:
    if isinstance(signal, str):
        return _Parser(signal).parse()
    raise CriterionError(f"the signal of a criterion is a text such as 'c.v' or 'mass.s^2', got {signal!r}")


def rms(x: str, t0: float | None = None, t1: float | None = None) -> Criterion:
    """sqrt(1/(t1 - t0) * integral of x^2 over [t0, t1])."""
    return _reduction("rms", x, *_window_args(t0, t1))


def mean(x: str, t0: float | None = None, t1: float | None = None) -> Criterion:
    """1/(t1 - t0) * integral of x over [t0, t1]."""
    return _reduction("mean", x, *_window_args(t0, t1))


def minimum(x: str, t0: float | None = None, t1: float | None = None) -> Criterion:
    """The smallest value of x on the output grid in [t0, t1] (`min` in criterion text)."""
    return _reduction("min", x, *_window_args(t0, t1))


def maximum(x: str, t0: float | None = None, t1: float | None = None) -> Criterion:
    """The largest value of x on the output grid in [t0, t1] (`max` in criterion text)."""
    return _reduction("max", x, *_window_args(t0, t1))


def integral(x: str, t0: float | None = None, t1: float | None = None) -> Criterion:
    """The integral of x dt over [t0, t1], trapezoidal on the output grid."""
    return _reduction("integral", x, *_window_args(t0, t1))


def final(x: str) -> Criterion:
    """x at the last output time."""
    return _reduction("final", x)


def initial(x: str) -> Criterion:
    """x at the first output time."""
    return _reduction("initial", x)


def at(x: str, t: float) -> Criterion:
    """x at time t (linear interpolation between output times)."""
    return _reduction("at", x, t)


def overshoot(x: str) -> Criterion:
    """(peak - final) / (final - initial) * 100: percent of the step, the peak taken in its direction."""
    return _reduction("overshoot", x)


def settling_time(x: str, tol: float = SETTLING_TOL) -> Criterion:
    """The last time x is outside final(x) +- tol*|final(x) - initial(x)|, from the start of the run."""
    return _reduction("settling_time", x, tol)


def _window_args(t0, t1) -> tuple:
    if (t0 is None) != (t1 is None):
        raise CriterionError("give both ends of a window (t0 and t1) or neither")
    return () if t0 is None else (t0, t1)


# ---- evaluation with forward-mode gradients --------------------------------------------------------
def _signal(source, name: str):
    """(values over t, gradient (len(t), n_params) or None) of a variable of `source`."""
    if name == "time":
        return np.asarray(source.t, float), None
    values = np.asarray(source[name], float)
    gradient = source.gradient(name) if hasattr(source, "gradient") else None
    return values, gradient


def evaluate_node(node: Node, source) -> tuple:
    """(value, gradient or None) of `node`; a signal's value is an array over `source.t`."""
    if isinstance(node, Number):
        return np.float64(node.value), None
    if isinstance(node, Variable):
        return _signal(source, node.name)
    if isinstance(node, Unary):
        return _unary(node.op, *evaluate_node(node.arg, source))
    if isinstance(node, Binary):
        return _binary(node.op, evaluate_node(node.left, source), evaluate_node(node.right, source))
    return _reduce(node, source)


def _scaled(g, factor):
    """g * factor with factor broadcast over the parameter axis (None stays None)."""
    return None if g is None else g * np.asarray(factor)[..., None]


def _add(a, b):
    if a is None:
        return b
    return a if b is None else a + b


_POINTWISE_RULES = {  # value -> (f(value), f'(value))
    "abs": lambda v: (np.abs(v), np.sign(v)),
    "sqrt": lambda v: (np.sqrt(v), 0.5 / np.sqrt(v)),
    "exp": lambda v: (np.exp(v), np.exp(v)),
    "log": lambda v: (np.log(v), 1.0 / v),
    "sin": lambda v: (np.sin(v), np.cos(v)),
    "cos": lambda v: (np.cos(v), -np.sin(v)),
    "tanh": lambda v: (np.tanh(v), 1.0 - np.tanh(v) ** 2),
}


def _unary(op: str, v, g):
    if op == "-":
        return -v, None if g is None else -g
    with np.errstate(all="ignore"):
        value, slope = _POINTWISE_RULES[op](v)
    return value, _scaled(g, slope)


def _binary(op: str, left, right):
    (a, ga), (b, gb) = left, right
    with np.errstate(all="ignore"):
        if op == "+":
            return a + b, _add(ga, gb)
        if op == "-":
            return a - b, _add(ga, None if gb is None else -gb)
        if op == "*":
            return a * b, _add(_scaled(ga, b), _scaled(gb, a))
        if op == "/":
            return a / b, _add(_scaled(ga, 1.0 / b), _scaled(gb, -a / (b * b)))
        value = a ** b
        grad = _scaled(ga, b * a ** (b - 1.0))
        if gb is not None:
            grad = _add(grad, _scaled(gb, value * np.log(np.abs(a))))
        return value, grad


def _reduce(node: Reduction, source) -> tuple:
    v, g = evaluate_node(node.signal, source)
    t = np.asarray(source.t, float)
    if np.ndim(v) == 0:  # a number: every reduction of a constant is the constant (integral: times T)
        v = np.full(t.shape, float(v))
        g = None if g is None else np.repeat(np.asarray(g)[None, :], len(t), axis=0)
    if len(t) == 0:
        return np.float64(math.nan), None
    return _REDUCERS[node.fn](t, v, g, node.args)


def _window(t, v, g, args):
    """The grid points in [t0, t1], with the ends added by linear interpolation."""
    if not args:
        return t, v, g
    t0, t1 = max(args[0], t[0]), min(args[1], t[-1])
    if t1 < t0:
        raise CriterionError(f"the window [{args[0]:g}, {args[1]:g}] lies outside the run [{t[0]:g}, {t[-1]:g}]")
    inside = (t > t0) & (t < t1)
    tw = np.concatenate([[t0], t[inside], [t1]])
    vw = np.concatenate([[_interp(t, v, t0)], v[inside], [_interp(t, v, t1)]])
    gw = None if g is None else np.vstack([_interp_rows(t, g, t0), g[inside], _interp_rows(t, g, t1)])
    return tw, vw, gw


def _interp(t, v, at_time):
    return float(np.interp(at_time, t, v))


def _interp_rows(t, g, at_time):
    """Row of g (shape (len(t), n)) at a time, linearly interpolated."""
    k = int(np.clip(np.searchsorted(t, at_time) - 1, 0, max(len(t) - 2, 0)))
    if len(t) == 1 or t[k + 1] == t[k]:
        return g[k][None, :]
    w = (at_time - t[k]) / (t[k + 1] - t[k])
    return ((1 - w) * g[k] + w * g[k + 1])[None, :]


def _trapezoid(t, v, g):
    dt = np.diff(t)
    value = float(np.sum(0.5 * dt * (v[1:] + v[:-1])))
    grad = None if g is None else (0.5 * dt[:, None] * (g[1:] + g[:-1])).sum(axis=0)
    return value, grad


def _integral(t, v, g, args):
    return _trapezoid(*_window(t, v, g, args))


def _mean(t, v, g, args):
    tw, vw, gw = _window(t, v, g, args)
    span = tw[-1] - tw[0]
    if span <= 0:
        return float(vw[0]), None if gw is None else gw[0]
    value, grad = _trapezoid(tw, vw, gw)
    return value / span, None if grad is None else grad / span


def _rms(t, v, g, args):
    square = (v * v, _scaled(g, 2 * v))
    value, grad = _mean(t, *square, args)
    root = math.sqrt(max(value, 0.0))
    return root, None if grad is None else grad / (2 * root) if root > 0 else grad * 0


def _extreme(pick):
    def reducer(t, v, g, args):
        tw, vw, gw = _window(t, v, g, args)
        k = int(pick(vw))
        return float(vw[k]), None if gw is None else gw[k]
    return reducer


def _final(t, v, g, args):
    return float(v[-1]), None if g is None else g[-1]


def _initial(t, v, g, args):
    return float(v[0]), None if g is None else g[0]


def _at(t, v, g, args):
    return _interp(t, v, args[0]), None if g is None else _interp_rows(t, g, args[0])[0]


def _overshoot(t, v, g, args):
    step = v[-1] - v[0]
    if step == 0:
        return 0.0, None if g is None else np.zeros(g.shape[1])
    k = int(np.argmax(v) if step > 0 else np.argmin(v))
    value = (v[k] - v[-1]) / step * 100.0
    if g is None:
        return value, None
    d_step = g[-1] - g[0]
    grad = ((g[k] - g[-1]) / step - (v[k] - v[-1]) * d_step / step ** 2) * 100.0
    return value, grad


def _settling_time(t, v, g, args):
    """The last crossing of |x - final| = band, interpolated; its gradient by implicit differentiation."""
    tol = args[0] if args else SETTLING_TOL
    final_value, band = v[-1], tol * abs(v[-1] - v[0])
    distance = np.abs(v - final_value) - band
    outside = np.flatnonzero(distance > 0)
    if outside.size == 0:
        return 0.0, None if g is None else np.zeros(g.shape[1])
    k = int(outside[-1])
    if k + 1 >= len(t):
        return float(t[-1] - t[0]), None if g is None else np.zeros(g.shape[1])
    w = distance[k] / (distance[k] - distance[k + 1])
    value = float(t[k] + w * (t[k + 1] - t[k]) - t[0])
    if g is None:
        return value, None
    # g(t, p) = |x(t) - x_final| - tol*|x_final - x_0| = 0 at the settling time:
    # dt/dp = -(dg/dp) / (dg/dt), with dg/dt the slope of the interpolated crossing
    side = np.sign(v[k] - final_value)
    row = (1 - w) * g[k] + w * g[k + 1]
    sign_step = np.sign(v[-1] - v[0])
    dg_dp = side * (row - g[-1]) - tol * sign_step * (g[-1] - g[0])
    slope = (distance[k + 1] - distance[k]) / (t[k + 1] - t[k])
    return value, -dg_dp / slope


_REDUCERS = {
    "integral": _integral, "mean": _mean, "rms": _rms, "min": _extreme(np.argmin), "max": _extreme(np.argmax),
    "final": _final, "initial": _initial, "at": _at, "overshoot": _overshoot, "settling_time": _settling_time,
}
