"""Kept user functions as Python: `function_source(functions, calls) -> (source, call names)`.

Each `FlatFunction` (a checked body, `compiler/funcbody.py`) becomes one Python
function of numpy values, `_fn_<mangled name>(inputs...) -> tuple of outputs`,
printed statement by statement: `for` over ranges, `while`, `if`, `break`,
`return`, assignments with copy semantics for arrays, `assert` as a
`FunctionError`. Names are mangled (`v_` variables, `i_` iterators), so no text
of the model reaches the source except through the checked AST; literals are
printed with `repr`.

Modelica's operators are typed: every expression's base type (Real, Integer,
Boolean, String) and number of dimensions follow from the declarations, so `*`
of two arrays is a matrix product and of anything else a plain product, an
Integer subscript is printed as `i - 1`, a Real one is checked. Sizes are
run-time values (`size(x, 1)`), so one function serves every call signature.

Each call signature of the equations (`flat.FunctionCall`) becomes a module-level
`KeptFunction` (runtime/functions.py); the returned map names it and its
partial derivatives for the expression printer (`pycode.Printer.calls`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..lang import ast
from ..lang.diagnostics import error
from . import astutil, symbolic
from .flat import FlatFunction, FunctionCall, FunctionVariable

MAX_PARTIAL_ORDER = 3  # partial derivatives of kept calls printed for the Jacobian and index reduction

IMPORTS = '''\
import math

import numpy as np

try:
    from mphlang.runtime import functions as _rt
except ImportError:  # a standalone copy written by `mph compile`
    from mphlang_runtime import functions as _rt
'''


def mangle(name: str) -> str:
    """A Python identifier for a Modelica name, one-to-one: `_` doubled, other characters as `_xx`."""
    out = []
    for char in name:
        if char == "_":
            out.append("__")
        elif char.isascii() and char.isalnum():
            out.append(char)
        else:
            out.append(f"_{ord(char):02x}" if ord(char) < 256 else f"_u{ord(char):x}_")
    return "".join(out)


def function_name(name: str) -> str:
    """The generated Python function of FlatFunction `name`."""
    return "_fn_" + mangle(name)


def function_source(functions, calls) -> tuple[str, dict]:
    """The generated functions and call sites, and {symengine name: Python callable} for the printer:
    `functions` the FlatFunctions, `calls` the call signatures (`solveir.KeptCall`) of a SolveIR."""
    functions = {f.name: f for f in functions}
    parts = [IMPORTS]  # also for messages with String() (`message_code`)
    for function in functions.values():
        parts.append(BodyPrinter(function, functions).source())
    names: dict[str, str] = {}
    for k, call in enumerate(calls):
        target = f"_kept{k}"
        parts.append(_call_site(target, call, functions))
        names[call.key] = target
        for order in range(1, MAX_PARTIAL_ORDER + 1):
            names[call.key + symbolic.PARTIAL_MARK * order] = f"{target}_d{order}"
    return "\n\n\n".join(parts), names


_STRING_OPTIONS = {"significantDigits": "significant_digits", "minimumLength": "minimum_length",
                   "leftJustified": "left_justified", "format": "format"}


def message_code(message: str, parts: tuple, printer) -> str:
    """Python code of an assert or terminate message: the literal `message`, or, when it formats
    values at run time, its `parts` (`str` and `solveir.Formatted`) formatted where it is evaluated."""
    if not parts:
        return repr(str(message))
    pieces = []
    for part in parts:
        if isinstance(part, str):
            pieces.append(repr(part))
            continue
        extra = "".join(f", {_STRING_OPTIONS[k]}={repr(v) if isinstance(v, str) else printer.print(v)}"
                        for k, v in part.options)
        pieces.append(f"_rt.m_string({printer.print(part.value)}{extra})")
    return " + ".join(pieces) or "''"


def run_now(functions: dict[str, FlatFunction], name: str, args: list):
    """Call FlatFunction `name` on numeric `args` now (a size or parameter needed while flattening):
    its outputs as a tuple of numbers and numpy arrays. The source is generated from the checked
    bodies only, like the model's."""
    source = "\n\n\n".join([IMPORTS] + [BodyPrinter(f, functions).source() for f in functions.values()])
    namespace: dict = {"__name__": "mphlang_constant_functions"}
    exec(compile(source, f"<mphlang functions of {name}>", "exec"), namespace)  # noqa: S102 - our own source
    return namespace[function_name(name)](*args)


def _call_site(target: str, call: FunctionCall, functions: dict[str, FlatFunction]) -> str:
    """`target = KeptFunction(...)` for one call signature, with its derivative chain, and the partials."""
    lines = [f"{target} = {_kept_expression(call.function, call.input_shapes, call.output_shapes, functions, 0)}"]
    for order in range(1, MAX_PARTIAL_ORDER + 1):
        indices = ", ".join(f"j{i}" for i in range(order))
        lines.append(f"{target}_d{order} = lambda k, {indices}, *a: {target}.partial(k, ({indices},), *a)")
    return "\n".join(lines)


def _kept_expression(name: str, input_shapes, output_shapes, functions, depth: int) -> str:
    """`_rt.KeptFunction(...)` of function `name` at these sizes; its derivative function nested."""
    function = functions[name]
    inputs = function.inputs()
    types = [v.type_name for v in inputs]
    derivative, seeded = "None", ()
    if function.derivative is not None and depth < MAX_PARTIAL_ORDER:
        seeded = tuple(v.type_name == "Real" and v.name not in function.no_derivative for v in inputs)
        seeds = tuple(shape for shape, s in zip(input_shapes, seeded) if s)
        derivative = _kept_expression(function.derivative, tuple(input_shapes) + seeds, output_shapes,
                                      functions, depth + 1)
    return (f"_rt.KeptFunction({name!r}, {function_name(name)}, {list(map(list, input_shapes))!r}, {types!r}, "
            f"{list(map(list, output_shapes))!r}, derivative={derivative}, seeded={seeded!r})")


# ---------------------------------------------------------------- bodies


@dataclass(frozen=True)
class Typed:
    """The code of an expression with its base type and number of dimensions."""

    code: str
    kind: str = "Real"
    ndim: int = 0


_DTYPES = {"Integer": "np.int64", "Boolean": "bool", "Real": "float", "String": "object"}
_ZEROS = {"Integer": "0", "Boolean": "False", "Real": "0.0", "String": "''"}


class BodyPrinter:
    """Prints one FlatFunction as a Python function."""

    def __init__(self, function: FlatFunction, functions: dict[str, FlatFunction]) -> None:
        self.function = function
        self.functions = functions
        self.variables = {v.name: v for v in function.variables}
        self.iterators: list[dict[str, Typed]] = []
        self.lines: list[str] = []
        self.depth = 1
        self.temporaries = 0

    def source(self) -> str:
        inputs = self.function.inputs()
        params, defaulted = [], False
        for v in inputs:
            defaulted = defaulted or v.default is not None
            params.append(f"v_{mangle(v.name)}" + ("=None" if defaulted else ""))
        self.lines = [f"def {function_name(self.function.name)}({', '.join(params)}):"]
        for v in inputs:
            if v.default is not None:
                self.emit(f"if v_{mangle(v.name)} is None:")
                self.emit(f"    v_{mangle(v.name)} = {self.value(v.default).code}")
        for v in self.function.variables:
            if v.role != "input":
                self.emit(f"v_{mangle(v.name)} = {self._initial(v)}")
        for statement in self.function.body:
            self.statement(statement)
        self.emit(f"return {self._outputs()}")
        return "\n".join(self.lines)

    def emit(self, line: str) -> None:
        self.lines.append("    " * self.depth + line)

    def _initial(self, v: FunctionVariable) -> str:
        """The value a variable starts with: its binding, else zeros of its declared size."""
        if v.default is not None:
            return self._copy(self.value(v.default), v.type_name)
        if not v.dims:
            return _ZEROS[v.type_name]
        if any(d is None for d in v.dims):
            return "None"  # `:`: sized by its first assignment
        sizes = ", ".join(f"int({self.value(d).code})" for d in v.dims)
        return f"np.zeros(({sizes},), dtype={_DTYPES[v.type_name]})"

    def _outputs(self) -> str:
        names = [f"v_{mangle(v.name)}" for v in self.function.outputs()]
        return "(" + "".join(f"{n}, " for n in names) + ")"

    # ------------------------------------------------------------ statements

    def statement(self, st) -> None:
        getattr(self, "_" + type(st).__name__)(st)

    def block(self, statements) -> None:
        self.depth += 1
        if not statements:
            self.emit("pass")
        for st in statements:
            self.statement(st)
        self.depth -= 1

    def _Assignment(self, st: ast.Assignment) -> None:
        value = self.value(st.value)
        if len(st.targets) == 1:
            target = st.targets[0]
            whole = self.variables.get(target.parts[0].name) if not target.parts[0].subscripts else None
            self.emit(f"{self.target(target)} = {self._copy(value, whole.type_name if whole else None)}")
            return
        self.temporaries += 1
        temporary = f"_t{self.temporaries}"
        self.emit(f"{temporary} = {self._call_code(st.value)}")
        for k, target in enumerate(st.targets):
            if target is not None:
                self.emit(f"{self.target(target)} = {temporary}[{k}]")

    def _copy(self, value: Typed, kind: str | None = None) -> str:
        """Arrays have value semantics: assigning one copies it, with the element type of the variable
        it is assigned to (`kind`), so a Real array given Integer literals stays Real."""
        return f"np.array({value.code}, dtype={_DTYPES[kind or value.kind]})" if value.ndim else value.code

    def target(self, ref: ast.ComponentRef) -> str:
        return self._ref(ref).code

    def _CallStatement(self, st: ast.CallStatement) -> None:
        call = st.call
        if call.func.dotted == "assert":
            self._assert(call)
        else:
            self.emit(self.value(call).code)

    def _assert(self, call: ast.Call) -> None:
        named = {n.name: n.value for n in call.named_args}
        arguments = list(call.args) + [named.get(k) for k in ("condition", "message", "level")[len(call.args):]]
        condition, message, level = (arguments + [None, None, None])[:3]
        if isinstance(level, ast.String) and level.value == "warning":
            return  # a warning does not stop the evaluation (MLS 8.3.7)
        text = self.value(message).code if message is not None else "'assertion failed'"
        self.emit(f"if not ({self.value(condition).code}):")
        self.emit(f"    _rt.fail({self.function.name!r} + ': ' + {text})")

    def _IfStatement(self, st: ast.IfStatement) -> None:
        for k, (condition, body) in enumerate(st.branches):
            self.emit(f"{'if' if k == 0 else 'elif'} {self.value(condition).code}:")
            self.block(body)
        if st.else_body:
            self.emit("else:")
            self.block(st.else_body)

    def _ForStatement(self, st: ast.ForStatement) -> None:
        """Several indices nest, the first outermost (as `for` equations unroll)."""
        for index in st.indices:
            code, element = self.iteration(index, st.body)
            self.emit(f"for i_{mangle(index.name)} in {code}:")
            self.iterators.append({index.name: element})
            self.depth += 1
        for statement in st.body:
            self.statement(statement)
        if not st.body:
            self.emit("pass")
        self.depth -= len(st.indices)
        del self.iterators[len(self.iterators) - len(st.indices):]

    def _WhileStatement(self, st: ast.WhileStatement) -> None:
        self.emit(f"while {self.value(st.condition).code}:")
        self.block(st.body)

    def _Return(self, st) -> None:
        self.emit(f"return {self._outputs()}")

    def _Break(self, st) -> None:
        self.emit("break")

    def iteration(self, index: ast.ForIndex, body) -> tuple[str, Typed]:
        """(Python iterable, type of its elements) of one iterator."""
        if index.range is None:
            uses = astutil.index_uses(body, index.name)
            if not uses:
                raise error("EC020", f"the iterator `{index.name}` has no range and indexes no array", index.span)
            ref, dimension = uses[0]
            return f"range(1, np.shape({self._ref(ref).code})[{dimension}] + 1)", Typed("", "Integer")
        rng = index.range
        if isinstance(rng, ast.Range):
            start, stop = self.value(rng.start), self.value(rng.stop)
            if rng.step is None and start.kind == stop.kind == "Integer":
                return f"range({start.code}, {stop.code} + 1)", Typed("", "Integer")
            step = self.value(rng.step) if rng.step is not None else Typed("1", "Integer")
            kind = "Integer" if start.kind == step.kind == stop.kind == "Integer" else "Real"
            return f"_rt.m_range({start.code}, {step.code}, {stop.code})", Typed("", kind)
        values = self.value(rng)
        return values.code, Typed("", values.kind, max(values.ndim - 1, 0))

    # ------------------------------------------------------------ expressions

    def value(self, node) -> Typed:
        """The code and type of an expression."""
        method = getattr(self, "_e" + type(node).__name__, None)
        if method is None:
            raise error("EC020", f"cannot generate code for `{type(node).__name__}` in function "
                        f"`{self.function.name}`", getattr(node, "span", None))
        return method(node)

    def _eNumber(self, node: ast.Number) -> Typed:
        if node.is_integer:
            return Typed(repr(int(node.value)), "Integer")
        return Typed(repr(float(node.value)))

    def _eString(self, node: ast.String) -> Typed:
        return Typed(repr(node.value), "String")

    def _eBoolean(self, node: ast.Boolean) -> Typed:
        return Typed(repr(bool(node.value)), "Boolean")

    def _eComponentRef(self, node: ast.ComponentRef) -> Typed:
        return self._ref(node)

    def _ref(self, ref: ast.ComponentRef) -> Typed:
        part = ref.parts[0]
        for scope in reversed(self.iterators):
            if part.name in scope:
                element = scope[part.name]
                return Typed(f"i_{mangle(part.name)}", element.kind, element.ndim)
        variable = self.variables[part.name]
        base = f"v_{mangle(part.name)}"
        if not part.subscripts:
            return Typed(base, variable.type_name, len(variable.dims))
        indices, kept = [], 0
        for dimension, sub in enumerate(part.subscripts):
            code, keeps = self._subscript(sub, base, dimension)
            indices.append(code)
            kept += keeps
        return Typed(f"{base}[{', '.join(indices)}]", variable.type_name, kept)

    def _subscript(self, sub, base: str, dimension: int) -> tuple[str, bool]:
        """(Python index, whether it keeps the dimension) of one 1-based subscript."""
        end = f"np.shape({base})[{dimension}]"
        if isinstance(sub, ast.Colon):
            return ":", True
        if isinstance(sub, ast.Range) and sub.step is None:
            return f"{self._index(sub.start, end)}:{self._with_end(sub.stop, end).code}", True
        value = self._with_end(sub, end)
        if value.ndim:
            return f"np.asarray({value.code}, dtype=np.int64) - 1", True
        return self._index(sub, end), False

    def _index(self, sub, end: str) -> str:
        """A checked 0-based index: a subscript below 1 must not wrap around as Python's would."""
        return f"_rt.m_index({self._with_end(sub, end).code})"

    def _with_end(self, node, end: str) -> Typed:
        """`node` with `end` standing for the size `end`."""
        saved, self._end = getattr(self, "_end", None), end
        try:
            return self.value(node)
        finally:
            self._end = saved

    def _eEnd(self, node) -> Typed:
        return Typed(self._end, "Integer")

    def _eUnaryOp(self, node: ast.UnaryOp) -> Typed:
        operand = self.value(node.operand)
        if node.op == "not":
            code = f"np.logical_not({operand.code})" if operand.ndim else f"(not {operand.code})"
            return Typed(code, "Boolean", operand.ndim)
        return Typed(f"({node.op}{operand.code})", operand.kind, operand.ndim)

    def _eBinaryOp(self, node: ast.BinaryOp) -> Typed:
        left, right = self.value(node.left), self.value(node.right)
        return binary(node.op, left, right)

    def _eIfExpr(self, node: ast.IfExpr) -> Typed:
        otherwise = self.value(node.else_value)
        code, kind = otherwise.code, otherwise.kind
        for condition, branch in reversed(node.branches):
            value = self.value(branch)
            kind = "Real" if "Real" in (kind, value.kind) else value.kind
            code = f"({value.code} if {self.value(condition).code} else {code})"
        return Typed(code, kind, otherwise.ndim)

    def _eArrayConstructor(self, node: ast.ArrayConstructor) -> Typed:
        elements = [self.value(e) for e in node.elements]
        kind = _joined_kind(elements)
        return Typed(f"np.array([{', '.join(e.code for e in elements)}], dtype={_DTYPES[kind]})", kind,
                     1 + max((e.ndim for e in elements), default=0))

    def _eMatrix(self, node: ast.Matrix) -> Typed:
        rows = "[" + ", ".join("[" + ", ".join(self.value(e).code for e in row) + "]" for row in node.rows) + "]"
        return Typed(f"_rt.m_matrix({rows})", "Real", 2)

    def _eRange(self, node: ast.Range) -> Typed:
        start, stop = self.value(node.start), self.value(node.stop)
        step = self.value(node.step) if node.step is not None else Typed("1", "Integer")
        kind = "Integer" if start.kind == step.kind == stop.kind == "Integer" else "Real"
        return Typed(f"np.array(_rt.m_range({start.code}, {step.code}, {stop.code}), dtype={_DTYPES[kind]})",
                     kind, 1)

    def _eComprehension(self, node: ast.Comprehension) -> Typed:
        code, element = self._generator(node)
        if node.bare:
            return Typed(f"({code})", element.kind, element.ndim)
        return Typed(f"np.array([{code}], dtype={_DTYPES[element.kind]})", element.kind,
                     element.ndim + len(node.indices))

    def _generator(self, node: ast.Comprehension) -> tuple[str, Typed]:
        """`e for i_j in J for i_i in I` of `{e for i in I, j in J}` (the last iterator outermost)."""
        clauses = []
        for index in reversed(node.indices):
            code, element = self.iteration(index, node.value)
            clauses.append(f"for i_{mangle(index.name)} in {code}")
            self.iterators.append({index.name: element})
        try:
            value = self.value(node.value)
        finally:
            del self.iterators[len(self.iterators) - len(node.indices):]
        if len(node.indices) > 1 and not node.bare:  # nested lists give the extra dimensions
            inner = f"{value.code} {clauses[-1]}"
            for clause in reversed(clauses[:-1]):
                inner = f"[{inner}] {clause}"
            return inner, value
        return f"{value.code} {' '.join(clauses)}", value

    def _eCall(self, node: ast.Call) -> Typed:
        name = node.func.dotted
        if name in self.functions:
            first = self.functions[name].outputs()[0]
            return Typed(f"{self._call_code(node)}[0]", first.type_name, len(first.dims))
        if len(node.args) == 1 and isinstance(node.args[0], ast.Comprehension) and node.args[0].bare:
            code, element = self._generator(node.args[0])
            return Typed(f"_rt.m_reduce({name!r}, ({code}))", "Real" if name != "sum" else element.kind,
                         element.ndim)
        args = [self.value(a) for a in node.args]
        named = {n.name: self.value(n.value) for n in node.named_args}
        return builtin(name, args, named, node)

    def _call_code(self, node: ast.Call) -> str:
        args = [self.value(a).code for a in node.args]
        args += [f"v_{mangle(n.name)}={self.value(n.value).code}" for n in node.named_args]
        return f"{function_name(node.func.dotted)}({', '.join(args)})"


def _joined_kind(values) -> str:
    kinds = {v.kind for v in values}
    if not kinds:
        return "Real"
    if len(kinds) == 1:
        return kinds.pop()
    return "Real" if kinds <= {"Real", "Integer"} else "Real"


# ---------------------------------------------------------------- operators and built-ins

_RELATIONS = {"<": "<", "<=": "<=", ">": ">", ">=": ">=", "==": "==", "<>": "!="}


def binary(op: str, left: Typed, right: Typed) -> Typed:
    """A binary operator of Modelica on typed operands."""
    ndim = max(left.ndim, right.ndim)
    if op in ("and", "or"):
        code = f"np.logical_{op}({left.code}, {right.code})" if ndim else f"({left.code} {op} {right.code})"
        return Typed(code, "Boolean", ndim)
    if op in _RELATIONS:
        return Typed(f"({left.code} {_RELATIONS[op]} {right.code})", "Boolean", ndim)
    if left.kind == "String" or right.kind == "String":
        return Typed(f"({left.code} + {right.code})", "String")
    integral = "Integer" if left.kind == right.kind == "Integer" and op in ("+", "-", "*", ".+", ".-", ".*") \
        else "Real"
    if op == "*" and left.ndim and right.ndim:
        result = left.ndim + right.ndim - 2
        return Typed(f"_rt.m_mul({left.code}, {right.code})", integral, result)
    if op in ("^", ".^"):
        if op == "^" and left.ndim:
            return Typed(f"np.linalg.matrix_power({left.code}, int({right.code}))", "Real", left.ndim)
        code = f"np.power({left.code}, {right.code})" if ndim else f"_rt.m_pow({left.code}, {right.code})"
        return Typed(code, "Real", ndim)
    symbol = op.lstrip(".")
    if left.ndim and right.ndim:
        return Typed(f"_rt.m_op(np.{_UFUNCS[symbol]}, {left.code}, {right.code}, {op!r})", integral, ndim)
    return Typed(f"({left.code} {symbol} {right.code})", integral, ndim)


_UFUNCS = {"+": "add", "-": "subtract", "*": "multiply", "/": "divide"}

_MATH = {name: f"math.{name}" for name in ("sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh",
                                           "exp", "log", "log10", "sqrt")}
_NUMPY = {"sin": "np.sin", "cos": "np.cos", "tan": "np.tan", "asin": "np.arcsin", "acos": "np.arccos",
          "atan": "np.arctan", "sinh": "np.sinh", "cosh": "np.cosh", "tanh": "np.tanh", "exp": "np.exp",
          "log": "np.log", "log10": "np.log10", "sqrt": "np.sqrt", "abs": "np.abs", "floor": "np.floor",
          "ceil": "np.ceil", "sign": "np.sign"}


def builtin(name: str, args: list[Typed], named: dict[str, Typed], node) -> Typed:
    """A call of a built-in of `funcbody.FUNCTION_BUILTINS`."""
    printer = _BUILTINS.get(name)
    if printer is None:
        raise error("EC020", f"the built-in `{name}` cannot be used in a function yet", node.span)
    try:
        return printer(args, named)
    except (IndexError, KeyError):
        raise error("EC020", f"wrong arguments for `{name}`", node.span) from None


def _elementwise(name: str):
    def print_it(args, named):
        x = args[0]
        if x.ndim:
            return Typed(f"{_NUMPY[name]}({x.code})", "Real", x.ndim)
        scalar = _MATH.get(name) or {"abs": "abs", "floor": "float(math.floor", "ceil": "float(math.ceil",
                                     "sign": "_rt.m_sign"}[name]
        closing = ")" if scalar.startswith("float(") else ""
        kind = x.kind if name in ("abs", "sign") else "Real"
        return Typed(f"{scalar}({x.code}){closing}", kind)
    return print_it


def _min_max(name: str):
    def print_it(args, named):
        if len(args) == 1:
            return Typed(f"np.{name}({args[0].code})", args[0].kind)
        return Typed(f"{name}({args[0].code}, {args[1].code})", _joined_kind(args))
    return print_it


def _sized(function: str):
    def print_it(args, named):
        sizes = ", ".join(f"int({a.code})" for a in args)
        return Typed(f"np.{function}(({sizes},))", "Real", len(args))
    return print_it


def _string(args, named):
    extra = "".join(f", {_STRING_OPTIONS[k]}={v.code}" for k, v in named.items())
    return Typed(f"_rt.m_string({args[0].code}{extra})", "String")


_BUILTINS = {
    **{name: _elementwise(name) for name in list(_MATH) + ["abs", "floor", "ceil", "sign"]},
    "integer": lambda a, n: Typed(f"int(math.floor({a[0].code}))", "Integer"),
    "Integer": lambda a, n: Typed(f"int({a[0].code})", "Integer"),
    "atan2": lambda a, n: Typed(f"math.atan2({a[0].code}, {a[1].code})"),
    "div": lambda a, n: Typed(f"_rt.m_div({a[0].code}, {a[1].code})", _joined_kind(a[:2])),
    "mod": lambda a, n: Typed(f"_rt.m_mod({a[0].code}, {a[1].code})", _joined_kind(a[:2])),
    "rem": lambda a, n: Typed(f"_rt.m_rem({a[0].code}, {a[1].code})", _joined_kind(a[:2])),
    "min": _min_max("min"), "max": _min_max("max"),
    "sum": lambda a, n: Typed(f"np.sum({a[0].code})", a[0].kind),
    "product": lambda a, n: Typed(f"np.prod({a[0].code})", a[0].kind),
    "size": lambda a, n: Typed(f"_rt.m_size({', '.join(x.code for x in a)})", "Integer", 1 if len(a) == 1 else 0),
    "ndims": lambda a, n: Typed(f"np.ndim({a[0].code})", "Integer"),
    "zeros": _sized("zeros"), "ones": _sized("ones"),
    "fill": lambda a, n: Typed(f"np.full(({''.join(f'int({x.code}), ' for x in a[1:])}), {a[0].code}, "
                               f"dtype={_DTYPES[a[0].kind]})", a[0].kind, len(a) - 1 + a[0].ndim),
    "identity": lambda a, n: Typed(f"np.eye(int({a[0].code}))", "Real", 2),
    "transpose": lambda a, n: Typed(f"np.swapaxes({a[0].code}, 0, 1).copy()", a[0].kind, a[0].ndim),
    "cross": lambda a, n: Typed(f"np.cross({a[0].code}, {a[1].code})", "Real", 1),
    "outerProduct": lambda a, n: Typed(f"np.outer({a[0].code}, {a[1].code})", "Real", 2),
    "diagonal": lambda a, n: Typed(f"np.diag({a[0].code})", "Real", 2),
    "skew": lambda a, n: Typed(f"_rt.m_skew({a[0].code})", "Real", 2),
    "symmetric": lambda a, n: Typed(f"(np.triu({a[0].code}) + np.triu({a[0].code}, 1).T)", "Real", 2),
    "linspace": lambda a, n: Typed(f"np.linspace({a[0].code}, {a[1].code}, int({a[2].code}))", "Real", 1),
    "cat": lambda a, n: Typed(f"_rt.m_cat({', '.join(x.code for x in a)})", "Real", a[1].ndim),
    "scalar": lambda a, n: Typed(f"np.asarray({a[0].code}).flat[0]", a[0].kind),
    "vector": lambda a, n: Typed(f"np.ravel({a[0].code}).copy()", a[0].kind, 1),
    "matrix": lambda a, n: Typed(f"_rt.m_to_matrix({a[0].code})", a[0].kind, 2),
    "array": lambda a, n: Typed(f"np.array([{', '.join(x.code for x in a)}], dtype=float)", "Real",
                                1 + a[0].ndim),
    "noEvent": lambda a, n: a[0],
    "smooth": lambda a, n: a[1],
    "homotopy": lambda a, n: a[0] if a else n["actual"],
    "String": _string,
}
