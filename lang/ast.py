"""The `.mph` syntax tree: frozen dataclasses, one per construct.

Every node carries a `span` (keyword-only, excluded from equality), so
`parse(print(tree)) == tree` compares syntax only. The tree holds syntax,
nothing resolved: names are plain dotted references, sizes are unevaluated
expressions. Sequences are tuples so nodes are hashable.

Conventions:
- An optional part that is absent is `None`; an empty list is `()`.
- Operators are stored as their source text: `+ - * / ^ .+ .- .* ./ .^
  == <> < <= > >= and or not`.
- `Real x, y;` becomes two `Component`s sharing prefixes and type.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

from .source import Span


@dataclass(frozen=True)
class Node:
    """Base of every syntax node."""

    span: Span | None = field(default=None, compare=False, repr=False, kw_only=True)
    """Where the node was written; None for synthesised nodes."""


def descendants(root: Node):
    """Every node below `root` (and `root`), depth first in source order, with an explicit stack:
    a file's nesting never becomes Python recursion. Tuples (lists, branch pairs) are walked through."""
    stack: list = [root]
    while stack:
        item = stack.pop()
        if isinstance(item, tuple):
            stack.extend(reversed(item))
        elif isinstance(item, Node):
            yield item
            stack.extend(reversed([getattr(item, name) for name in item.__dataclass_fields__ if name != "span"]))

# ---------------------------------------------------------------- expressions


@dataclass(frozen=True)
class Number(Node):
    """A numeric literal; `is_integer` for literals without '.', 'e' or 'E'."""

    value: float | int
    is_integer: bool = False


@dataclass(frozen=True)
class String(Node):
    """A string literal, escapes already decoded."""

    value: str


@dataclass(frozen=True)
class Boolean(Node):
    """`true` or `false`."""

    value: bool


@dataclass(frozen=True)
class Colon(Node):
    """A bare `:` subscript (all elements)."""


@dataclass(frozen=True)
class End(Node):
    """`end` used inside a subscript."""


@dataclass(frozen=True)
class RefPart(Node):
    """One dotted part of a component reference: `name[subscripts]`."""

    name: str
    subscripts: tuple["Expr", ...] = ()


@dataclass(frozen=True)
class ComponentRef(Node):
    """`a.b[i].c`; `time` is the reference with the single part `time`.

    `is_global` for a leading dot (`.Modelica.Constants.pi`).
    """

    parts: tuple[RefPart, ...]
    is_global: bool = False

    @property
    def dotted(self) -> str:
        """The reference without subscripts, e.g. `a.b.c`."""
        return ".".join(p.name for p in self.parts)


@dataclass(frozen=True)
class UnaryOp(Node):
    """`-x`, `+x`, `not x`."""

    op: str
    operand: "Expr"


@dataclass(frozen=True)
class BinaryOp(Node):
    """Arithmetic, element-wise, relational and logical binary operators."""

    op: str
    left: "Expr"
    right: "Expr"


@dataclass(frozen=True)
class IfExpr(Node):
    """`if c1 then e1 elseif c2 then e2 else e3`."""

    branches: tuple[tuple["Expr", "Expr"], ...]
    """(condition, value) pairs, the `if` first then each `elseif`."""
    else_value: "Expr"


@dataclass(frozen=True)
class NamedArg(Node):
    """`name = value` in a call."""

    name: str
    value: "Expr"


@dataclass(frozen=True)
class Call(Node):
    """A function call: built-in (`der`, `sin`, ...) or user function."""

    func: ComponentRef
    args: tuple["Expr", ...] = ()
    named_args: tuple[NamedArg, ...] = ()


@dataclass(frozen=True)
class ArrayConstructor(Node):
    """`{a, b, c}`."""

    elements: tuple["Expr", ...]


@dataclass(frozen=True)
class Matrix(Node):
    """`[a, b; c, d]`: rows of expressions."""

    rows: tuple[tuple["Expr", ...], ...]


@dataclass(frozen=True)
class Range(Node):
    """`start:stop` or `start:step:stop`."""

    start: "Expr"
    stop: "Expr"
    step: "Expr | None" = None


@dataclass(frozen=True)
class Comprehension(Node):
    """`{value for i in r, j in s}` (MLS 10.4.1); as the only argument of a reduction call,
    `sum(value for i in r)`, it is `bare` (written without braces)."""

    value: "Expr"
    indices: tuple["ForIndex", ...]
    bare: bool = False


@dataclass(frozen=True)
class OutputTuple(Node):
    """`(a, , c)`: the outputs a multi-output call is equated or assigned to (None for a skipped slot)."""

    elements: tuple["Expr | None", ...]


Expr = Union[
    Number, String, Boolean, Colon, End, ComponentRef, UnaryOp, BinaryOp,
    IfExpr, Call, ArrayConstructor, Matrix, Range, Comprehension, OutputTuple,
]


# ---------------------------------------------------------------- modifiers


@dataclass(frozen=True)
class Modification(Node):
    """`(arguments) = binding`: either part may be absent."""

    arguments: tuple["Argument", ...] = ()
    binding: Expr | None = None


@dataclass(frozen=True)
class ElementModification(Node):
    """`each final a.b(...) = e "description"` inside a modification."""

    name: tuple[str, ...]
    """The dotted name, e.g. ('p', 'v', 'start')."""
    modification: Modification | None = None
    each: bool = False
    final: bool = False
    description: str = ""


@dataclass(frozen=True)
class Constraint(Node):
    """`constrainedby A(x = 2)` after a replaceable element (MLS 7.3.2): what a redeclaration must be a
    subtype of; its modification applies to the original and to every redeclared element."""

    type_name: "ComponentRef"
    modification: Modification | None = None


@dataclass(frozen=True)
class Redeclaration(Node):
    """`redeclare B a(y = 8)`, `replaceable Real x = 2` or `redeclare model M = X` inside a
    modification (MLS 7.3): it replaces the element of that name."""

    element: "Component | ClassDef"
    each: bool = False
    final: bool = False
    in_body: bool = False
    """Written as an element of a class body (`extends A; redeclare B a;`), not in a modification."""

    @property
    def name(self) -> tuple[str, ...]:
        """The replaced element's name, as `ElementModification.name`."""
        return (self.element.name,)


Argument = Union[ElementModification, Redeclaration]


@dataclass(frozen=True)
class Annotation(Node):
    """`annotation(...)`, kept as data; only `experiment` has a meaning."""

    arguments: tuple[ElementModification, ...] = ()


# ---------------------------------------------------------------- elements


@dataclass(frozen=True)
class TypePrefix(Node):
    """The prefixes of a declaration or short class."""

    flow: bool = False
    variability: str | None = None
    """None, `parameter`, `constant` or `discrete`."""
    causality: str | None = None
    """None, `input` or `output`."""
    stream: bool = False
    """Declared `stream` in a connector: a quantity carried by the connector's flow (MLS 15.1)."""


@dataclass(frozen=True)
class Component(Node):
    """One declared component: `parameter Real R[2](unit="Ohm") = {1, 2} "desc";`."""

    name: str
    type_name: ComponentRef
    prefix: TypePrefix = TypePrefix()
    final: bool = False
    dims: tuple[Expr, ...] = ()
    """Array dimensions after the name: `x[3]`."""
    type_dims: tuple[Expr, ...] = ()
    """Array dimensions after the type: `Real[3] x`."""
    modification: Modification | None = None
    description: str = ""
    annotation: Annotation | None = None
    protected: bool = False
    inner: bool = False
    """Declared `inner`: the `outer` components of that name below it are this one (MLS 5.4)."""
    outer: bool = False
    """Declared `outer`: it is the `inner` component of that name of the nearest enclosing instance."""
    condition: Expr | None = None
    """`Resistor r if useR;`: present only when this parameter expression is true (MLS 4.4.5)."""
    replaceable: bool = False
    """Declared `replaceable`: a redeclaration may give it another type (MLS 7.3)."""
    redeclare: bool = False
    """Declared `redeclare` in a class body: it replaces the inherited element of its name."""
    constraint: Constraint | None = None
    """Its `constrainedby` clause."""


@dataclass(frozen=True)
class Extends(Node):
    """`extends Base(modifiers);`."""

    base: ComponentRef
    modification: Modification | None = None
    annotation: Annotation | None = None
    protected: bool = False
    inherited: bool = False
    """The implicit clause of `model extends M ... end M`: its base is the `M` the enclosing class
    inherits, not this class itself (MLS 7.3.1, class extends)."""


@dataclass(frozen=True)
class Import(Node):
    """`import A.B.C;` (kind `single`), `import A.B.*;` (`wildcard`), `import X = A.B;` (`alias`)."""

    name: ComponentRef
    kind: str = "single"
    alias: str | None = None
    description: str = ""
    protected: bool = False


# ---------------------------------------------------------------- equations


@dataclass(frozen=True)
class SimpleEquation(Node):
    """`lhs = rhs`."""

    lhs: Expr
    rhs: Expr
    description: str = ""


@dataclass(frozen=True)
class ConnectEquation(Node):
    """`connect(a, b)`."""

    a: ComponentRef
    b: ComponentRef
    description: str = ""


@dataclass(frozen=True)
class ForIndex(Node):
    """`i in 1:N`; `range` None for Modelica's implicit range (not supported later)."""

    name: str
    range: Expr | None = None


@dataclass(frozen=True)
class ForEquation(Node):
    """`for i in 1:N, j in 1:M loop ... end for`."""

    indices: tuple[ForIndex, ...]
    body: tuple["Equation", ...]
    description: str = ""


@dataclass(frozen=True)
class IfEquation(Node):
    """`if c then ... elseif ... else ... end if`."""

    branches: tuple[tuple[Expr, tuple["Equation", ...]], ...]
    else_body: tuple["Equation", ...] = ()
    description: str = ""


@dataclass(frozen=True)
class WhenEquation(Node):
    """`when c then ... elsewhen ... end when`."""

    branches: tuple[tuple[Expr, tuple["Equation", ...]], ...]
    description: str = ""


@dataclass(frozen=True)
class CallEquation(Node):
    """A call in equation position: `reinit(x, e)`, `assert(...)`, `terminate(...)`."""

    call: Call
    description: str = ""


Equation = Union[SimpleEquation, ConnectEquation, ForEquation, IfEquation, WhenEquation, CallEquation]


@dataclass(frozen=True)
class EquationSection(Node):
    """`equation` or `initial equation` followed by equations."""

    equations: tuple[Equation, ...]
    initial: bool = False


# ---------------------------------------------------------------- statements


@dataclass(frozen=True)
class Assignment(Node):
    """`target := value`; several targets for `(a, b) := f(x)` (None for a skipped slot)."""

    targets: tuple[ComponentRef | None, ...]
    value: Expr
    description: str = ""


@dataclass(frozen=True)
class CallStatement(Node):
    """A call as a statement: `assert(...)`, `terminate(...)`, `reinit(...)`."""

    call: Call
    description: str = ""


@dataclass(frozen=True)
class IfStatement(Node):
    """`if c then ... elseif ... else ... end if;` in an algorithm."""

    branches: tuple[tuple[Expr, tuple["Statement", ...]], ...]
    else_body: tuple["Statement", ...] = ()
    description: str = ""


@dataclass(frozen=True)
class ForStatement(Node):
    """`for i in r loop ... end for;` in an algorithm."""

    indices: tuple[ForIndex, ...]
    body: tuple["Statement", ...]
    description: str = ""


@dataclass(frozen=True)
class WhileStatement(Node):
    """`while c loop ... end while;`."""

    condition: Expr
    body: tuple["Statement", ...]
    description: str = ""


@dataclass(frozen=True)
class WhenStatement(Node):
    """`when c then ... elsewhen ... end when;` in an algorithm."""

    branches: tuple[tuple[Expr, tuple["Statement", ...]], ...]
    description: str = ""


@dataclass(frozen=True)
class Return(Node):
    """`return;`."""

    description: str = ""


@dataclass(frozen=True)
class Break(Node):
    """`break;`."""

    description: str = ""


Statement = Union[Assignment, CallStatement, IfStatement, ForStatement, WhileStatement, WhenStatement, Return, Break]


@dataclass(frozen=True)
class AlgorithmSection(Node):
    """`algorithm` or `initial algorithm` followed by statements."""

    statements: tuple[Statement, ...]
    initial: bool = False


# ---------------------------------------------------------------- classes


RESTRICTIONS = ("package", "model", "block", "connector", "record", "type", "function", "class")


@dataclass(frozen=True)
class ShortClassBody(Node):
    """The right side of `type Voltage = Real(unit="V");` / `connector RealInput = input Real;`."""

    base: ComponentRef
    prefix: TypePrefix = TypePrefix()
    dims: tuple[Expr, ...] = ()
    modification: Modification | None = None
    annotation: "Annotation | None" = None
    """`annotation(...)` after the short class definition."""
    literals: tuple[str, ...] = ()
    """`type E = enumeration(a, b, c)`: the literals in order (the base is then `Integer`: literal
    k has the ordinal k, MLS 4.8.5)."""
    unspecified: bool = False
    """`type E = enumeration(:)`: a placeholder any enumeration may redeclare (MLS 4.8.5.3)."""


@dataclass(frozen=True)
class LongClassBody(Node):
    """Everything between `model X "desc"` and `end X;`."""

    elements: tuple["Element", ...] = ()
    """Components, extends, imports and nested classes in declaration order."""
    equations: tuple[EquationSection, ...] = ()
    algorithms: tuple[AlgorithmSection, ...] = ()
    annotation: Annotation | None = None
    """The class annotation (`annotation(experiment(...));`)."""
    end_name: str = ""
    """The name repeated after `end`."""


@dataclass(frozen=True)
class ClassDef(Node):
    """A class definition of any restriction."""

    name: str
    restriction: str
    """One of RESTRICTIONS; `operator record` etc. are not in the language."""
    body: LongClassBody | ShortClassBody
    partial: bool = False
    final: bool = False
    encapsulated: bool = False
    description: str = ""
    protected: bool = False
    replaceable: bool = False
    """Declared `replaceable`: a redeclaration may put another class in its place (MLS 7.3)."""
    expandable: bool = False
    """`expandable connector`: its members come from the connections to it (MLS 9.1.3)."""
    redeclare: bool = False
    """Declared `redeclare`: it replaces the inherited class of its name."""
    constraint: Constraint | None = None
    """Its `constrainedby` clause."""
    unsupported: tuple = field(default=(), compare=False, repr=False)

    @property
    def extends_inherited(self) -> bool:
        """Whether this is a class extends, `model extends M ... end M` (its first element says so)."""
        elements = self.body.elements if isinstance(self.body, LongClassBody) else ()
        return bool(elements) and isinstance(elements[0], Extends) and elements[0].inherited
    """`EP014` diagnostics of constructs outside the subset written in this class (not in its nested
    classes): reported when the class is used, so an unused class does not refuse its file."""


Element = Union[Component, Extends, Import, ClassDef]


@dataclass(frozen=True)
class Module(Node):
    """One `.mph` file: an optional `within` clause and its classes."""

    classes: tuple[ClassDef, ...]
    within: ComponentRef | None = None
    file: str = field(default="<string>", compare=False)
