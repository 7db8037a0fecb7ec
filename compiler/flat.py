"""The flat model: the output of `compiler.flatten`, the input of `compiler.structure`.

Every name is a scalar flat name such as `r1.p.v` or `mass[2].flange_a.s`.
Expressions are symengine expressions over symbols that carry those names;
`compiler.symbolic` is the one place that builds them and defines the
special symbols: `time`, `der(x)` (a separate symbol per derivative,
`der(der(x))` for the second), `pre(x)`, and the uninterpreted functions
used for `noEvent`, `smooth`, `sample`, `edge`, `initial` and user
functions that could not be inlined.

Equations are residuals `lhs - rhs`; a conditional equation on a
time-varying condition is one residual holding a `Piecewise`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from ..lang.source import Span


class Variability(str, Enum):
    """How often a variable may change (Modelica §3.8)."""

    CONSTANT = "constant"
    PARAMETER = "parameter"
    DISCRETE = "discrete"
    CONTINUOUS = "continuous"


class OriginKind(str, Enum):
    """Why a flat equation exists; error messages and the REPL are built on it."""

    COMPONENT = "component"
    """Written in a component's (or the model's) equation section."""
    BINDING = "binding"
    """`Real v = p.v - n.v;` — a declaration equation."""
    CONNECTION = "connection"
    """Potentials of one connection set made equal."""
    FLOW_SUM = "flow_sum"
    """Flows of one connection set summed to zero."""
    UNCONNECTED_FLOW = "unconnected_flow"
    """A flow of a connector that is not connected, set to zero."""
    INITIAL = "initial"
    """From an `initial equation` section."""
    START = "start"
    """A `fixed = true` start value turned into an initial equation."""
    DIFFERENTIATED = "differentiated"
    """Made by index reduction from another equation."""


@dataclass(frozen=True)
class Origin:
    """Where a flat equation came from, in the user's terms."""

    kind: OriginKind
    component: str = ""
    """Instance path of the component that owns it (`""` for the top model)."""
    detail: str = ""
    """E.g. the two connectors of a connection, or `der 2 of eq 14`."""

    def describe(self) -> str:
        """A short phrase for the flat listing: `component r1`, `connect(r1.n, c.p)`, ..."""
        where = self.component or "top level"
        if self.detail:
            return f"{self.kind.value} {self.detail} ({where})"
        return f"{self.kind.value} ({where})"


@dataclass(frozen=True)
class FlatVariable:
    """One scalar variable of the flat model."""

    name: str
    """Flat name, e.g. `r1.p.v`, `m[2].s`."""
    type_name: str = "Real"
    """`Real`, `Integer`, `Boolean` or `String` (after resolving short classes)."""
    variability: Variability = Variability.CONTINUOUS
    causality: str | None = None
    """`input`, `output` or None."""
    flow: bool = False
    """Declared `flow` in a connector."""
    top_level: bool = False
    """Declared in the simulated model itself (its inputs are external inputs)."""
    binding: Any = None
    """Value expression of a parameter or constant (symengine), or None."""
    start: Any = None
    """The `start` attribute (symengine expression over parameters), or None."""
    fixed: bool | None = None
    """The `fixed` attribute as written, None when not given."""
    min: Any = None
    max: Any = None
    nominal: Any = None
    unit: str = ""
    display_unit: str = ""
    state_select: str = "default"
    """`never`, `avoid`, `default`, `prefer` or `always`."""
    description: str = ""
    """The description string of the declaration."""
    component: str = ""
    """Instance path of the component that declared it."""
    span: Span | None = None
    """The declaration in the source."""


@dataclass(frozen=True)
class FlatEquation:
    """One scalar residual equation `residual = 0`."""

    residual: Any
    """symengine expression `lhs - rhs`."""
    origin: Origin
    span: Span | None = None
    """The source equation (or declaration, or connect) it came from."""
    text: str = ""
    """The equation as written after flattening, `lhs = rhs`, for messages (symengine's fast printing)."""
    lhs: Any = None
    """The left side (symengine), when the equation was written as `lhs = rhs`; None otherwise."""
    rhs: Any = None
    """The right side, with `lhs`."""

    def equation_text(self) -> str:
        """`lhs = rhs` in Modelica syntax (for listings): from `lhs`/`rhs`, else `text`, else `0 = residual`."""
        if self.lhs is not None:
            return f"{_expr_text(self.lhs)} = {_expr_text(self.rhs)}"
        if self.text:
            return self.text
        return f"0 = {_expr_text(self.residual)}"


@dataclass(frozen=True)
class FlatWhen:
    """One `when` clause with its `elsewhen` branches, in priority order."""

    branches: tuple[tuple[Any, tuple["WhenAction", ...]], ...]
    """(condition, actions) pairs; conditions are symengine booleans."""
    component: str = ""
    span: Span | None = None


@dataclass(frozen=True)
class WhenAction:
    """What happens when a `when` branch fires."""

    kind: str
    """`assign` (discrete var := expr), `reinit` (state := expr) or `terminate`."""
    target: str = ""
    """Flat name of the variable assigned or reinitialised."""
    value: Any = None
    """symengine expression."""
    message: str = ""
    """For `terminate`."""
    span: Span | None = None


@dataclass(frozen=True)
class FlatAssert:
    """`assert(condition, message, level)`, checked during simulation."""

    condition: Any
    message: Any
    """A str, or a `symbolic.Text` with `String(x)` values formatted at run time."""
    component: str = ""
    span: Span | None = None
    level: str = "error"
    """`error` stops the simulation; `warning` (AssertionLevel.warning) does not (MLS 8.3.7)."""


@dataclass(frozen=True)
class FlatDelay:
    """One `delay(expression, delay, max)`: in the equations the application `delay(k, delay, time)` of
    its index k stands for expression(time - delay) (MLS 3.7.4.1), read from the run-time history."""

    expression: Any
    """The delayed expression (symengine)."""
    delay: Any
    """The delay time (symengine, >= 0)."""
    max_delay: Any
    """`dmax`: how far back the history must reach (the delay itself when it is a parameter)."""
    span: Span | None = None


@dataclass(frozen=True)
class FunctionVariable:
    """An input, output or protected variable of a kept function."""

    name: str
    type_name: str
    """`Real`, `Integer`, `Boolean` or `String`."""
    role: str
    """`input`, `output` or `protected`."""
    dims: tuple = ()
    """Checked size expressions (`lang.ast`), None for `:` (the size of the value given)."""
    default: Any = None
    """The checked binding (`lang.ast` expression), or None."""
    span: Span | None = None


@dataclass(frozen=True)
class FlatFunction:
    """A user function kept as code: its interface and its checked body.

    The body is the function's statements with every name resolved: a
    `ComponentRef` names one of `variables` or an iterator, package constants
    are literals, and a call names a built-in or another `FlatFunction` by its
    full name. Code generation prints it as it is (`compiler/funcgen.py`).
    """

    name: str
    """Full name, e.g. `Pkg.polyval`."""
    variables: tuple[FunctionVariable, ...]
    """Inputs, outputs and protected variables in declaration order."""
    body: tuple = ()
    """Checked `lang.ast` statements."""
    derivative: str | None = None
    """Full name of the function of `annotation(derivative = ...)` (MLS 12.7.1), or None."""
    no_derivative: tuple[str, ...] = ()
    """Inputs listed with `noDerivative`/`zeroDerivative`: the derivative function takes no seed for them."""
    span: Span | None = None

    def inputs(self) -> list[FunctionVariable]:
        """The inputs in declaration order (the order of positional arguments)."""
        return [v for v in self.variables if v.role == "input"]

    def outputs(self) -> list[FunctionVariable]:
        """The outputs in declaration order."""
        return [v for v in self.variables if v.role == "output"]

    def pretty(self) -> str:
        """The checked function as Modelica text."""
        from ..lang.printer import print_expr, print_statements

        lines = [f"function {self.name}"]
        for v in self.variables:
            prefix = "protected " if v.role == "protected" else f"{v.role} "
            dims = "[" + ", ".join(":" if d is None else print_expr(d) for d in v.dims) + "]" if v.dims else ""
            default = f" = {print_expr(v.default)}" if v.default is not None else ""
            lines.append(f"  {prefix}{v.type_name} {v.name}{dims}{default};")
        lines += ["algorithm", *print_statements(self.body, 1), f"end {self.name};"]
        return "\n".join(lines)


@dataclass(frozen=True)
class FunctionCall:
    """One call signature of a kept function in the equations: the argument sizes it is called with.

    The call `f(x, A)` with x of size 3 and A of size 2x2 is the symengine
    application `<key>(k, x[1], x[2], x[3], A[1,1], ...)` with `key` = `f#3;2x2`
    and k the element of the flattened outputs (first output first) it stands for.
    """

    function: str
    """The FlatFunction's full name."""
    input_shapes: tuple[tuple[int, ...], ...]
    output_shapes: tuple[tuple[int, ...], ...]


@dataclass(frozen=True)
class Sources:
    """The files a model was read from: what the generated-code cache must find unchanged."""

    files: dict[str, str] = field(default_factory=dict)
    """Every file read (the model's and the library files loaded) -> sha256 of its bytes."""
    top_level: dict[str, tuple[tuple[str, ...], bool]] = field(default_factory=dict)
    """Top-level names looked up in the library roots -> (the files seen for it in root order, up to
    the one used; whether one was used): a new file earlier on the path would change the answer."""
    roots: tuple[str, ...] = ()
    """The library roots searched, in order."""


@dataclass(frozen=True)
class FlatModel:
    """The whole model as scalar variables and equations."""

    name: str
    """Full name of the simulated class."""
    variables: dict[str, FlatVariable]
    """All variables (parameters and constants too), in declaration order."""
    equations: tuple[FlatEquation, ...]
    initial_equations: tuple[FlatEquation, ...] = ()
    whens: tuple[FlatWhen, ...] = ()
    asserts: tuple[FlatAssert, ...] = ()
    functions: dict[str, FlatFunction] = field(default_factory=dict)
    """User functions kept as code (not inlined), by full name, with the functions they call."""
    function_calls: dict[str, FunctionCall] = field(default_factory=dict)
    """The symengine function name of each call signature of a kept function -> the signature."""
    delays: tuple[FlatDelay, ...] = ()
    """The `delay(...)` operators, by the index their applications carry."""
    experiment: dict[str, float] = field(default_factory=dict)
    """From `annotation(experiment(...))`: StartTime, StopTime, Tolerance, Interval."""
    description: str = ""
    span: Span | None = None
    sources: Sources = field(default_factory=Sources, compare=False, repr=False)
    """The files the model was read from (for the cache of generated code)."""
    structural: dict[str, str] = field(default_factory=dict)
    """Parameters whose values were used while flattening (array sizes, `for` ranges, `if`
    conditions, the experiment annotation): name -> what needed the value. Their values are
    built into the model, so a new value needs a new compile."""

    def unknowns(self) -> list[FlatVariable]:
        """Continuous and discrete variables that are not top-level inputs."""
        return [
            v for v in self.variables.values()
            if v.variability in (Variability.CONTINUOUS, Variability.DISCRETE)
            and not (v.top_level and v.causality == "input")
        ]

    def parameters(self) -> list[FlatVariable]:
        """Parameters and constants."""
        return [
            v for v in self.variables.values()
            if v.variability in (Variability.PARAMETER, Variability.CONSTANT)
        ]

    def inputs(self) -> list[FlatVariable]:
        """Top-level inputs: the model's external inputs."""
        return [v for v in self.variables.values() if v.top_level and v.causality == "input"]

    def pretty(self) -> str:
        """Modelica's flat form: declarations, then one equation per line with its origin comment."""
        return _render_text(self)

    def __str__(self) -> str:
        return self.pretty()

    def to_dict(self) -> dict:
        """The model as plain JSON-able data (the schema is in `to_json`)."""
        return _render_dict(self)

    def to_json(self, indent: int | None = 2) -> str:
        """The model as JSON (`mph flatten --format json`).

        Schema (expressions are strings in Modelica-like syntax, spans are
        `{"file", "line", "col", "end_line", "end_col"}` or null)::

            {"name": str, "description": str,
             "experiment": {"StartTime": float, "StopTime": float, "Tolerance": float, "Interval": float},
             "variables": [{"name", "type", "variability": "constant|parameter|discrete|continuous",
                            "causality": "input|output|null", "flow": bool, "top_level": bool,
                            "binding", "start", "fixed": bool|null, "min", "max", "nominal",
                            "unit", "display_unit", "state_select", "description", "component", "span"}],
             "equations": [{"residual": str, "text": str,
                            "origin": {"kind": "component|binding|connection|flow_sum|unconnected_flow|
                                               initial|start|differentiated",
                                       "component": str, "detail": str},
                            "span"}],
             "initial_equations": [same as equations],
             "whens": [{"component", "span", "branches": [{"condition": str,
                        "actions": [{"kind": "assign|reinit|terminate", "target", "value", "message", "span"}]}]}],
             "asserts": [{"condition", "message", "component", "span"}],
             "functions": [str],
             "delays": [{"expression", "delay", "max_delay", "span"}]}
        """
        import json

        return json.dumps(self.to_dict(), indent=indent)

    def to_latex(self) -> str:
        """The equations as a LaTeX `align*` environment (sympy's printer; `der(x)` as a dot)."""
        return _render_latex(self)

    def _repr_latex_(self) -> str:
        """Notebooks show the equations typeset."""
        return "$$" + _render_latex(self) + "$$"

    def _repr_markdown_(self) -> str:
        """Notebooks without MathJax: the flat text as a code block."""
        return "```modelica\n" + _render_text(self) + "\n```\n"


# ---------------------------------------------------------------- renderers (behind pretty, to_json, to_latex)

_ATTRIBUTE_ORDER = (
    ("start", "start"), ("fixed", "fixed"), ("min", "min"), ("max", "max"), ("nominal", "nominal"),
    ("unit", "unit"), ("display_unit", "displayUnit"),
)


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _expr_text(value: Any) -> str:
    from .symbolic import to_modelica

    if isinstance(value, bool):
        return "true" if value else "false"
    return to_modelica(value)


def _declaration(v: FlatVariable) -> str:
    prefixes = []
    if v.variability in (Variability.PARAMETER, Variability.CONSTANT):
        prefixes.append(v.variability.value)
    elif v.variability == Variability.DISCRETE and v.type_name == "Real":
        prefixes.append("discrete")
    if v.causality:
        prefixes.append(v.causality)
    if v.flow:
        prefixes.append("flow")
    attributes = []
    for field_name, modelica_name in _ATTRIBUTE_ORDER:
        value = getattr(v, field_name)
        if value is None or value == "":
            continue
        attributes.append(f"{modelica_name} = {_quote(value) if isinstance(value, str) else _expr_text(value)}")
    if v.state_select != "default":
        attributes.append(f"stateSelect = StateSelect.{v.state_select}")
    text = " ".join(prefixes + [v.type_name, v.name])
    if attributes:
        text += "(" + ", ".join(attributes) + ")"
    if v.binding is not None:
        text += f" = {_quote(v.binding) if isinstance(v.binding, str) else _expr_text(v.binding)}"
    if v.description:
        text += " " + _quote(v.description)
    return text + ";"


def _where(span: Span | None) -> str:
    if span is None:
        return ""
    return f" at {span.file.replace(chr(92), '/').rsplit('/', 1)[-1]}:{span.line}"


def _equation_line(eq: FlatEquation) -> str:
    text = eq.equation_text()
    return f"  {text};  // {eq.origin.describe()}{_where(eq.span)}"


def _when_lines(when: FlatWhen) -> list[str]:
    lines = []
    for position, (condition, actions) in enumerate(when.branches):
        lines.append(f"  {'when' if position == 0 else 'elsewhen'} {_expr_text(condition)} then")
        for action in actions:
            if action.kind == "assign":
                lines.append(f"    {action.target} = {_expr_text(action.value)};")
            elif action.kind == "reinit":
                lines.append(f"    reinit({action.target}, {_expr_text(action.value)});")
            else:
                lines.append(f"    terminate({_quote(str(action.message))});")
    where = f"  // {when.component or 'top level'}{_where(when.span)}"
    lines.append("  end when;" + where)
    return lines


def _render_text(model: FlatModel) -> str:
    head = f"class {model.name}" + (f" {_quote(model.description)}" if model.description else "")
    lines = [f.pretty() for f in model.functions.values()] + [head]
    lines += [f"  {_declaration(v)}" for v in model.variables.values()]
    if model.initial_equations:
        lines.append("initial equation")
        lines += [_equation_line(eq) for eq in model.initial_equations]
    lines.append("equation")
    lines += [_equation_line(eq) for eq in model.equations]
    for when in model.whens:
        lines += _when_lines(when)
    for k, item in enumerate(model.delays):
        lines.append(f"  // delay({k}, ...) = delay({_expr_text(item.expression)}, {_expr_text(item.delay)}, "
                     f"{_expr_text(item.max_delay)}){_where(item.span)}")
    for item in model.asserts:
        lines.append(f"  assert({_expr_text(item.condition)}, {_quote(str(item.message))});  // {item.component or 'top level'}"
                     f"{_where(item.span)}")
    if model.experiment:
        settings = ", ".join(f"{k} = {v:g}" for k, v in model.experiment.items())
        lines.append(f"  annotation(experiment({settings}));")
    lines.append(f"end {model.name};")
    return "\n".join(lines) + "\n"


def _span_dict(span: Span | None) -> dict | None:
    if span is None:
        return None
    return {"file": span.file, "line": span.line, "col": span.col, "end_line": span.end_line,
            "end_col": span.end_col}


def _opt(value: Any) -> Any:
    if value is None or isinstance(value, (bool, str, int, float)):
        return value
    return _expr_text(value)


def _variable_dict(v: FlatVariable) -> dict:
    return {
        "name": v.name, "type": v.type_name, "variability": v.variability.value, "causality": v.causality,
        "flow": v.flow, "top_level": v.top_level, "binding": _opt(v.binding), "start": _opt(v.start),
        "fixed": v.fixed, "min": _opt(v.min), "max": _opt(v.max), "nominal": _opt(v.nominal),
        "unit": v.unit, "display_unit": v.display_unit, "state_select": v.state_select,
        "description": v.description, "component": v.component, "span": _span_dict(v.span),
    }


def _equation_dict(eq: FlatEquation) -> dict:
    return {
        "residual": _expr_text(eq.residual), "text": eq.equation_text(),
        "origin": {"kind": eq.origin.kind.value, "component": eq.origin.component, "detail": eq.origin.detail},
        "span": _span_dict(eq.span),
    }


def _when_dict(when: FlatWhen) -> dict:
    return {
        "component": when.component, "span": _span_dict(when.span),
        "branches": [
            {"condition": _expr_text(condition),
             "actions": [{"kind": a.kind, "target": a.target, "value": _opt(a.value), "message": a.message,
                          "span": _span_dict(a.span)} for a in actions]}
            for condition, actions in when.branches
        ],
    }


def _render_dict(model: FlatModel) -> dict:
    return {
        "name": model.name, "description": model.description, "experiment": dict(model.experiment),
        "variables": [_variable_dict(v) for v in model.variables.values()],
        "equations": [_equation_dict(eq) for eq in model.equations],
        "initial_equations": [_equation_dict(eq) for eq in model.initial_equations],
        "whens": [_when_dict(w) for w in model.whens],
        "asserts": [{"condition": _expr_text(a.condition), "message": str(a.message), "component": a.component,
                     "span": _span_dict(a.span)} for a in model.asserts],
        "functions": sorted(model.functions),
        "delays": [{"expression": _expr_text(d.expression), "delay": _expr_text(d.delay),
                    "max_delay": _expr_text(d.max_delay), "span": _span_dict(d.span)} for d in model.delays],
    }


def _latex_name(name: str) -> str:
    """`r1.p.v` as upright text; `der(x)` as a dot over x, `pre(x)` as pre(x)."""
    order = 0
    while name.startswith("der(") and name.endswith(")"):
        name, order = name[4:-1], order + 1
    pre = name.startswith("pre(") and name.endswith(")")
    if pre:
        name = name[4:-1]
    body = "\\mathrm{" + name.replace("_", "\\_") + "}"
    if order:
        body = "\\" + "d" * (order - 1) + "dot{" + body + "}" if order <= 3 else \
            "\\frac{d^{" + str(order) + "}}{dt^{" + str(order) + "}}" + body
    return "\\mathrm{pre}(" + body + ")" if pre else body


def _render_latex(model: FlatModel) -> str:
    import sympy

    lines = []
    for eq in model.initial_equations + model.equations:
        expr = sympy.sympify(eq.residual)
        names = {s: _latex_name(s.name) for s in expr.free_symbols}
        lines.append(f"  {sympy.latex(expr, symbol_names=names)} &= 0")
    return "\\begin{align*}\n" + " \\\\\n".join(lines) + "\n\\end{align*}\n"
