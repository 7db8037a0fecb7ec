"""Instantiation: a class with its modifiers becomes a tree of component instances.

`instantiate(cls, world)` builds an `InstanceTree`: one `Instance` per
component (array components have one per element), with its class resolved
(short classes followed to their base), its effective modification (Modelica
§7.2: the outer modification wins over the `extends` modifiers, which win over
the declaration's, which win over the type's), its prefixes, and array sizes
evaluated. Parameters are evaluated here only where structure depends on them
(array sizes; `for` ranges and `if` conditions are evaluated by `flatten`
through `InstanceTree.evaluate`); a non-parameter there is an `EI` error.

Modifier expressions keep the scope they were written in (`BoundExpr`): the
instance path where their component names resolve and the class where their
type and constant names are looked up.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace
from itertools import product

import numpy as np

from ..lang import ast, limits
from ..lang.diagnostics import CompileError, Diagnostic, Note
from ..lang.source import Span
from . import restrictions, symbolic
from .containment import SizeBudget, check_nesting
from .lookup import BUILTINS, ClassRef, ClassWorld, Found, closest, extends_too_deep

log = logging.getLogger(__name__)

ATTRIBUTES = ("start", "fixed", "min", "max", "nominal", "unit", "displayUnit", "stateSelect", "quantity")
"""Attributes of the predefined types a modifier may set (Modelica §4.9)."""


@dataclass(frozen=True)
class BoundExpr:
    """A modifier or binding expression with the scope it was written in."""

    expr: ast.Expr
    scope: str | None
    """Instance path where its component names resolve (`""` is the model); None: no instance."""
    lexical: ClassRef | None
    """Class where its class and constant names are looked up."""
    index: tuple[int, ...] = ()
    """1-based element of the expression's array value this binding stands for (`()` = all)."""
    shape: tuple[int, ...] = ()
    """The declared sizes `index` runs over: the value's leading sizes must be these (MLS 10.1)."""
    fields: tuple[tuple[int, str], ...] = ()
    """For a field of a record bound as a whole (`R r2 = r1`): (how many entries of `index` come
    before it, field name) per level, outermost first (`records.pick_bound`)."""


@dataclass(frozen=True)
class Redeclared:
    """A redeclaration (`redeclare B a(y = 8)`, `redeclare model M = X`) with the scope it was written in."""

    element: ast.Component | ast.ClassDef
    lexical: ClassRef
    """Class where its type name is looked up."""
    scope: str | None = None
    """Instance path where the names of its own modification resolve."""
    in_body: bool = False
    """An element of a class body (`redeclare B a;`): it keeps its own visibility."""


@dataclass(frozen=True)
class Mod:
    """A merged modification: a binding and modifications of sub-elements."""

    binding: BoundExpr | None = None
    children: dict[str, "Mod"] = field(default_factory=dict)
    """Sub-element name -> modification, in written order."""
    each: bool = False
    final: bool = False
    span: Span | None = None
    redeclare: tuple[Redeclared, ...] = ()
    """The redeclarations of the element this modifies, outermost (the effective one) first (MLS 7.3)."""

    @property
    def empty(self) -> bool:
        """Whether the modification changes nothing."""
        return self.binding is None and not self.children and not self.redeclare


EMPTY = Mod()


@dataclass(frozen=True, eq=False)
class Instance:
    """One component instance (or the simulated model itself, with path `""`)."""

    path: str
    """Flat instance path, e.g. `r1`, `m[2]`, `a.b[1,2].c`."""
    cls: ClassRef
    """The resolved class: a long class, or a predefined type for scalar variables."""
    kind: str
    """Restriction of the declared type as written (`connector` for `RealInput = input Real`)."""
    mod: Mod = EMPTY
    variability: str | None = None
    """None, `parameter`, `constant` or `discrete` (inherited from enclosing components)."""
    causality: str | None = None
    flow: bool = False
    stream: bool = False
    """A stream variable (or a record of them) of a connector (MLS 15.1)."""
    in_expandable: bool = False
    """A member (or part of one) of an expandable connector: its causality adapts to the connection."""
    overdetermined: str = ""
    """Path of the overdetermined instance (a type or record with an `equalityConstraint`, MLS 9.4)
    this is or is part of, else empty."""
    decl: ast.Component | None = None
    owner: ClassRef | None = None
    """The class whose body declares this component (lexical scope of its declaration)."""
    dims: tuple[int, ...] = ()
    """Array sizes; an array instance holds its elements in `elements`."""
    children: dict[str, "Instance"] = field(default_factory=dict)
    """Components by name, in declaration order."""
    elements: dict[tuple[int, ...], "Instance"] = field(default_factory=dict)
    """Elements of an array instance by 1-based index."""
    parent: str | None = None
    """Path of the enclosing instance (None for the model)."""
    in_connector: bool = False
    """Part of a connector (the connector itself or anything inside it)."""
    enumeration: str = ""
    """Full name of its enumeration type (`type E = enumeration(...)`), else empty: it holds an ordinal."""

    @property
    def is_array(self) -> bool:
        """An array of components (its elements are the instances)."""
        return bool(self.dims)

    @property
    def is_scalar(self) -> bool:
        """A scalar variable of a predefined type."""
        return self.cls.is_builtin and not self.dims

    @property
    def is_connector(self) -> bool:
        """Declared with a connector type."""
        return self.kind == "connector"

    @property
    def span(self) -> Span | None:
        """The declaration."""
        return self.decl.span if self.decl is not None else None

    def leaves(self):
        """Scalar variables below this instance, in declaration order."""
        if self.is_array:
            for element in self.elements.values():
                yield from element.leaves()
        elif self.cls.is_builtin:
            yield self
        else:
            for child in self.children.values():
                if child.parent == self.path:  # not an `outer` component (the inner one's leaves are its own)
                    yield from child.leaves()


@dataclass(frozen=True)
class ClassInfo:
    """What a class contributes once `extends` are followed: components, equations, algorithms."""

    cls: ClassRef
    components: tuple[tuple[ast.Component, ClassRef, tuple[ast.Extends, ...]], ...]
    """(declaration, declaring class, the chain of extends clauses leading to it, outermost first)."""
    equations: tuple[tuple[ast.EquationSection, ClassRef], ...]
    algorithms: tuple[tuple[ast.AlgorithmSection, ClassRef], ...]
    extends_owner: dict[int, ClassRef] = field(default_factory=dict)
    """id(Extends) -> the class containing that extends clause."""
    by_name: dict[str, int] = field(default_factory=dict)
    """Component name -> its position in `components` (lookups stay O(1) in big models)."""


class StructuralError(Exception):
    """A value needed while flattening that is not known then (a non-parameter, say)."""

    def __init__(self, code: str, message: str, span: Span | None, notes: tuple[Note, ...] = ()) -> None:
        super().__init__(message)
        self.diagnostic = Diagnostic(code, message, span, notes)


class AbsentComponent(StructuralError):
    """A reference to a conditional component whose condition is false (a `connect` to it is dropped)."""


class AlreadyReported(Exception):
    """A name whose declaration already failed with a reported error; the use is skipped silently."""


@dataclass(frozen=True)
class InstanceTree:
    """The instantiated model: the root instance, every instance by path, and the evaluator."""

    root: Instance
    nodes: dict[str, Instance]
    """Every instance by path (array instances and their elements included)."""
    builder: "Instantiator" = field(repr=False)
    """Name resolution and parameter evaluation over this tree (used by `flatten`)."""

    def evaluate(self, expr: ast.Expr, scope: str | None, lexical: ClassRef | None,
                 loop: dict | None = None, what: str = "this value"):
        """The value of `expr` known while flattening (parameters evaluated); EI errors otherwise."""
        return self.builder.evaluate(expr, scope, lexical, loop or {}, what)

    def class_info(self, cls: ClassRef) -> ClassInfo:
        """The components and equations of `cls`, extends followed."""
        return self.builder.class_info(cls)


def instantiate(cls: ClassRef, world: ClassWorld, raise_errors: bool = True,
                modifiers: dict[str, float] | None = None) -> InstanceTree:
    """Instantiate class `cls` as the simulated model (Modelica §5.6).

    With `raise_errors=False` the errors stay in `tree.builder.errors` (flatten
    goes on to report its own problems with them). `modifiers` ({dotted name: value})
    modify the model as `Model(a.b = value)` would (`simulate` with a new structural parameter).
    """
    builder = Instantiator(world)
    root = builder.root(cls, modifiers)
    builder.complete(root)
    if raise_errors:
        builder.raise_errors()
    return InstanceTree(root, builder.nodes, builder)


class Instantiator:
    """Builds instances lazily (a parameter may be needed before its turn) and evaluates parameters."""

    def __init__(self, world: ClassWorld) -> None:
        self.world = world
        self.nodes: dict[str, Instance] = {}
        self.errors: list[Diagnostic] = []
        self._infos: dict[int, ClassInfo] = {}
        self._extends_mods: dict[tuple[str, int], Mod] = {}
        self._values: dict[str, object] = {}
        self._symbolic_leaves = False  # variables read as symbols: only a shape is evaluated (`_shape_value`)
        self._evaluating: list[str] = []
        self._error_keys: set = set()
        self.failed: set[str] = set()
        self.instance_lookups = 0
        """Class names resolved through an instance's redeclarations (`Medium.cp`): equations that
        read one are not reused as a template for other instances of their class."""
        self._hidden_inners: dict[tuple[str, str], Instance] = {}
        """(path, name) -> the inner part of an `inner outer` component (MLS 5.4): what the outer
        components below it stand for, while the name itself is the enclosing inner one."""
        self._making: set[str] = set()
        """Paths whose instances are being made (a declaration that needs itself is EI006)."""
        self.absent: set[str] = set()
        self.equality_constraints: dict[str, ClassRef] = {}
        """Overdetermined instance path -> the class declaring its `equalityConstraint` (MLS 9.4)."""
        """Paths of the conditional components whose condition is false (MLS 4.4.5): never instantiated."""
        self.evaluated: dict[str, str] = {}
        """Parameters whose values were needed while flattening (path -> what needed it first):
        changing one of them changes the model itself, not a value of its generated code."""
        self._shape_refs: set[int] = set()
        """ids of the references that are the first argument of `size` or `ndims` (see `evaluate`)."""
        self._types: dict[tuple[int, int], tuple] = {}
        self._leaves: dict[int, list] = {}
        self._checked: set[int] = set()
        """Paths whose instantiation failed (already reported)."""
        self.budget = SizeBudget(limits.current().elements)
        """Scalar instances created so far, against the model's element limit."""

    # ------------------------------------------------------------ errors

    def error(self, code: str, message: str, span: Span | None, *notes: Note) -> None:
        """Record an error once (lazily built instances may meet the same problem twice)."""
        key = (code, message, span)
        if key not in self._error_keys:
            self._error_keys.add(key)
            self.errors.append(Diagnostic(code, message, span, tuple(notes)))

    def guarded(self, action):
        """Run `action`, recording its error instead of raising; None on error."""
        try:
            return action()
        except StructuralError as err:
            self.error(err.diagnostic.code, err.diagnostic.message, err.diagnostic.span, *err.diagnostic.notes)
        except CompileError as err:
            for diag in err.diagnostics:
                self.error(diag.code, diag.message, diag.span, *diag.notes)
        except AlreadyReported:
            pass
        return None

    def structural(self) -> tuple[str, ...]:
        """Paths of the parameters whose values were evaluated (sizes, ranges, conditions...)."""
        return tuple(path for path in self._values if not path.startswith("#"))

    def raise_errors(self) -> None:
        """Raise the collected errors, ordered by location."""
        if self.errors:
            raise CompileError(sorted(self.errors, key=_location))

    # ------------------------------------------------------------ classes

    def class_info(self, cls: ClassRef, chain: tuple[ClassRef, ...] = ()) -> ClassInfo:
        """Components, equations and algorithms of `cls` with its bases' (cached per class)."""
        if id(cls) in self._infos:
            return self._infos[id(cls)]
        if any(c is cls for c in chain):
            names = " -> ".join(c.full_name for c in chain + (cls,))
            raise CompileError([Diagnostic("EI001", f"extends cycle: {names}", cls.cdef.span)])
        if len(chain) >= limits.current().extends_depth:
            raise extends_too_deep(cls, limits.current().extends_depth)
        info = self._collect(cls, chain + (cls,))
        self._infos[id(cls)] = info
        self.check_used(cls)
        return info

    def check_used(self, cls: ClassRef) -> None:
        """Record the static rules a class the model uses breaks (`compiler.restrictions`), once per class."""
        if id(cls) not in self._checked:
            self._checked.add(id(cls))
            for problem in restrictions.class_problems(self.world, cls):
                self.error(problem.code, problem.message, problem.span, *problem.notes)

    def _collect(self, cls: ClassRef, chain: tuple[ClassRef, ...]) -> ClassInfo:
        components, equations, algorithms, owners = [], [], [], {}
        skipped: list[ast.Component] = []  # inherited after a declaration of the same name
        seen: set[str] = set()
        redeclarations = {e.name: e for e in cls.elements() if isinstance(e, ast.Component) and e.redeclare}
        for element in cls.elements():
            if isinstance(element, ast.Extends):
                base = self._base_class(element, cls)
                if base is None:
                    continue
                info = self.class_info(base, chain)
                element = _with_redeclarations(element, info, redeclarations)
                owners[id(element)] = cls
                owners.update(info.extends_owner)
                for comp, owner, via in info.components:
                    if comp.name not in seen:
                        seen.add(comp.name)
                        components.append((comp, owner, (element,) + via))
                    else:
                        skipped.append(comp)
                equations += info.equations
                algorithms += info.algorithms
            elif isinstance(element, ast.Component) and element.redeclare:
                continue  # it modifies the inherited element through its extends clause
            elif isinstance(element, ast.Component) and element.name not in seen:
                seen.add(element.name)
                components.append((element, cls, ()))
        for name, element in redeclarations.items():
            if name not in seen:
                self.error("EI033", f"`redeclare {name}`: no base class of `{cls.name}` has an element `{name}` "
                           "to redeclare (MLS 7.3)", element.span)
        self._check_duplicates(cls, components, skipped)
        if isinstance(cls.cdef.body, ast.LongClassBody):
            equations += [(section, cls) for section in cls.cdef.body.equations]
            algorithms += [(section, cls) for section in cls.cdef.body.algorithms]
        by_name = {comp.name: position for position, (comp, _, _) in enumerate(components)}
        return ClassInfo(cls, tuple(components), tuple(equations), tuple(algorithms), owners, by_name)

    def _check_duplicates(self, cls: ClassRef, components: list, skipped: list) -> None:
        """MLS §7.3: a component declared both locally and by a base (or by two bases) must be
        identical, whichever comes first in the class."""
        kept = {comp.name: comp for comp, _owner, _via in components}
        inherited = {comp.name: comp for comp, _owner, via in components if via}
        for element in cls.elements():
            if isinstance(element, ast.Component) and not element.redeclare \
                    and inherited.get(element.name) not in (None, element):
                self.error("EI024", f"`{element.name}` is declared here and inherited with a different "
                           f"declaration (MLS §7.3)", element.span,
                           Note("the other declaration", inherited[element.name].span))
        for comp in skipped:
            first = kept[comp.name]
            if comp != first:
                self.error("EI024", f"`{comp.name}` is declared here and inherited with a different "
                           f"declaration (MLS §7.3)", first.span, Note("the other declaration", comp.span))

    def _base_class(self, element: ast.Extends, cls: ClassRef) -> ClassRef | None:
        base = self.world.resolve_base(element, cls)
        base, _mods, _prefix, _dims = self.resolve_type(base, element.span)
        return None if base.is_builtin else base

    def resolve_type(self, cls: ClassRef, span: Span | None):
        """Follow short classes: (base class, their modifications outer first, merged prefix, dims)."""
        mods: list[Mod] = []
        prefix = ast.TypePrefix()
        dims: list[ast.Expr] = []
        kind_chain = []
        while cls.cdef is not None:
            body = cls.cdef.body
            kind_chain.append(cls)
            if len(kind_chain) > 50:
                raise CompileError([Diagnostic("EI001", f"short class cycle at `{cls.full_name}`", span)])
            extended = _type_extends(cls)
            if extended is not None:  # `type Angle extends Real; function ... end Angle;` (MLS 4.8)
                if extended.modification is not None:
                    mods.append(self.mod_from_ast(extended.modification, None, cls))
                base = self.world.resolve_base(extended, cls)
                if base.cdef is not None and not isinstance(base.cdef.body, ast.ShortClassBody) \
                        and _type_extends(base) is None:
                    break  # a structured base: the type stays a class of its own
                cls = base
                continue
            if not isinstance(body, ast.ShortClassBody):
                break
            if body.modification is not None:
                mods.append(self.mod_from_ast(body.modification, None, cls.parent))
            prefix = _merge_prefix(prefix, body.prefix)
            dims += list(body.dims)
            cls = self.world.resolve_class_ref(body.base, cls.parent, body.base.span)
        return cls, mods, prefix, tuple(dims)

    # ------------------------------------------------------------ modifications

    def mod_from_ast(self, modification: ast.Modification | None, scope: str | None,
                     lexical: ClassRef | None, final: bool = False, each: bool = False) -> Mod:
        """The Mod of a written modification, its expressions bound to (`scope`, `lexical`)."""
        if modification is None:
            return Mod(final=final, each=each)
        if len(modification.arguments) > 1:
            for problem in restrictions.modification_problems(modification):
                self.error(problem.code, problem.message, problem.span, *problem.notes)
        binding = None
        if modification.binding is not None:
            binding = BoundExpr(modification.binding, scope, lexical)
        children: dict[str, Mod] = {}
        for argument in modification.arguments:
            if isinstance(argument, ast.Redeclaration):
                inner = self._redeclaration_mod(argument, scope, lexical)
                head = argument.element.name
                children[head] = self.merge(children[head], inner, head) if head in children else inner
                continue
            inner = self.mod_from_ast(argument.modification, scope, lexical, argument.final, argument.each)
            inner = replace(inner, span=argument.span)
            for name in reversed(argument.name[1:]):
                inner = Mod(children={name: inner}, each=argument.each, span=argument.span)
            head = argument.name[0]
            children[head] = self.merge(children[head], inner, head) if head in children else inner
        return Mod(binding, children, each, final, modification.span)

    def _redeclaration_mod(self, argument: ast.Redeclaration, scope: str | None, lexical: ClassRef | None) -> Mod:
        """The Mod of `redeclare ...` in a modification: the new element; its own modification is
        applied by `_make` only if it is the effective one (MLS 7.3.1)."""
        return Mod(each=argument.each, final=argument.final or argument.element.final, span=argument.span,
                   redeclare=(Redeclared(argument.element, lexical, scope, argument.in_body),))

    def merge(self, outer: Mod | None, inner: Mod | None, name: str) -> Mod:
        """Outer wins (Modelica §7.2.4); modifying a `final` element is EI002."""
        if outer is None or outer.empty and not outer.final:
            return inner if inner is not None else (outer or EMPTY)
        if inner is None or inner.empty and not inner.final:
            return outer
        if outer.redeclare and inner.final:
            self.error("EI002", f"`{name}` is final and cannot be redeclared (MLS 7.3)", outer.span,
                       Note("declared final here", inner.span))
            return inner
        if inner.final and outer.binding is not None:
            self.error("EI002", f"`{name}` is final and cannot be modified", outer.binding.expr.span
                       or outer.span, Note("declared final here", inner.span))
            return inner
        children = dict(inner.children)
        for key, child in outer.children.items():
            children[key] = self.merge(child, inner.children.get(key), key)
        if inner.final:
            children = {k: self._final_child(k, inner.children.get(k), v) for k, v in children.items()}
        binding = outer.binding if outer.binding is not None else inner.binding
        each = outer.each if outer.binding is not None else inner.each
        return Mod(binding, children, each, inner.final or outer.final, outer.span or inner.span,
                   outer.redeclare + inner.redeclare)

    def _final_child(self, key: str, inner: Mod | None, merged: Mod) -> Mod:
        if inner is not None and merged.binding is not inner.binding:
            self.error("EI002", f"`{key}` is final and cannot be modified", merged.span,
                       Note("declared final here", inner.span))
            return inner
        return merged

    def merge_all(self, mods: list[Mod | None], name: str) -> Mod:
        """Merge a list of modifications, the outermost first."""
        result: Mod | None = None
        for mod in reversed(mods):
            result = mod if result is None else self.merge(mod, result, name)
        return result or EMPTY

    # ------------------------------------------------------------ instances

    def root(self, cls: ClassRef, modifiers: dict[str, float] | None = None) -> Instance:
        """The instance of the simulated model, with `modifiers` applied as an outer modification."""
        if cls.cdef is not None and cls.cdef.partial:
            self.error("EI025", f"`{cls.full_name}` is partial and cannot be simulated (MLS §4.4.2)", cls.cdef.span)
        cls, mods, _prefix, _dims = self.resolve_type(cls, cls.cdef.span if cls.cdef else None)
        outer = [modifier_mod(modifiers, cls)] if modifiers else []
        node = Instance("", cls, cls.restriction, self.merge_all(outer + mods, cls.name))
        self.nodes[""] = node
        return node

    def complete(self, node: Instance) -> None:
        """Create every instance below `node`, in declaration order."""
        stack = [node]
        while stack:
            current = stack.pop()
            if current.is_array:
                stack.extend(reversed(list(current.elements.values())))
                continue
            if current.cls.is_builtin:
                continue
            info = self.class_info(current.cls)
            ordered = {}
            for comp, _owner, _via in info.components:
                child = self.guarded(lambda c=current, n=comp.name: self.child(c, n))
                if child is not None:
                    ordered[comp.name] = child
            for (path, name), hidden in self._hidden_inners.items():
                if path == current.path:
                    ordered[f"{name} (inner)"] = hidden  # flattened with the others, found by no name
            current.children.clear()
            current.children.update(ordered)
            self.guarded(lambda c=current, i=info: self._check_modified_names(c, i))
            stack.extend(reversed([c for c in ordered.values() if c.parent == current.path]))  # outer: elsewhere

    def _check_modified_names(self, node: Instance, info: ClassInfo) -> None:
        """EI009 for a modifier of an extends clause that names no component (MLS 7.2: a modification
        refers to an element of the class; flatten checks a component's own modifiers the same
        way); modifying a nested class (`extends A(B(x = 4))`) is outside the subset."""
        clauses = {id(ext): ext for _comp, _owner, via in info.components for ext in via}
        for ext in clauses.values():
            mod = self._extends_mod(node.path, ext, info)
            for key, child in mod.children.items():
                if key in info.by_name:
                    continue
                span = child.span or mod.span or ext.span
                found = self.world.member(node.cls, key)
                if found is not None and found.cls is not None and child.redeclare and not child.children:
                    continue  # a class redeclaration (`_replaced_class`)
                if found is not None and found.cls is not None:
                    raise StructuralError("EP014", f"modifying the class `{key}` in `extends {ext.base.dotted}` "
                                          "is not supported by mphlang (Modelica feature outside the .mph subset)",
                                          span)
                hints = closest(key, list(info.by_name))
                notes = (Note(f"did you mean `{hints[0]}`?"),) if hints else ()
                raise StructuralError("EI009", f"`{ext.base.dotted}` has no component `{key}` to modify", span,
                                      notes)

    def child(self, node: Instance, name: str) -> Instance | None:
        """Component `name` of `node`, created on first use; None if there is none."""
        if name in node.children:
            return node.children[name]
        if node.cls.is_builtin or node.is_array:
            return None
        info = self.class_info(node.cls)
        position = info.by_name.get(name)
        if position is None:
            return None
        comp, owner, via = info.components[position]
        path = f"{node.path}.{name}" if node.path else name
        if path in self.absent:
            return None
        if path in self.failed:
            raise AlreadyReported(path)
        if path in self._making:  # `Real a[a]`: its declaration needs itself
            self.failed.add(path)
            raise StructuralError("EI006", f"the declaration of `{path}` depends on `{path}` itself (its size, "
                                  "condition or type modification)", comp.span)
        self._making.add(path)
        try:
            if comp.condition is not None and not self._present(node, comp, owner):
                self.absent.add(path)
                return None
            created = self._inner_of(node, comp) if comp.outer else None
            if created is not None and comp.inner:  # `inner outer`: the name is the outer one; the
                hidden = self._make(node, replace(comp, outer=False), owner, via, info)  # inner serves below
                self._hidden_inners[(node.path, name)] = hidden
            created = created or self._make(node, comp, owner, via, info)
        except (StructuralError, CompileError):
            self.failed.add(path)
            raise
        finally:
            self._making.discard(path)
        node.children[name] = created
        return created

    def _present(self, node: Instance, comp: ast.Component, owner: ClassRef) -> bool:
        """The value of the condition of conditional component `comp` of `node` (MLS 4.4.5: a
        Boolean scalar parameter expression, evaluated where the component is declared)."""
        value = self.evaluate(comp.condition, node.path, owner, {}, f"the condition of `{comp.name}`")
        if isinstance(value, np.ndarray) or not symbolic.api.is_boolean_atom(value):
            raise StructuralError("EI032", f"the condition of `{comp.name}` must be a Boolean scalar, got "
                                  f"`{value}` (MLS 4.4.5)", comp.condition.span)
        return value == symbolic.se.true

    def _absent(self, path: str, ref: ast.ComponentRef, connect: bool) -> AbsentComponent:
        return AbsentComponent("EI032", f"`{path}` is a conditional component whose condition is false: it "
                               "is not part of the model" + ("" if connect else ", so nothing can refer to it "
                                                             "(MLS 4.4.5)"), ref.span)

    def _check_unconditional(self, inst: Instance, ref: ast.ComponentRef, connect: bool) -> None:
        """MLS 4.4.5: a conditional component is only modified or connected, never read by name."""
        if not connect and inst.decl is not None and inst.decl.condition is not None:
            raise StructuralError("EI032", f"`{inst.path}` is a conditional component: it can only be modified "
                                  "or used in `connect` equations (MLS 4.4.5)", ref.span,
                                  (Note("declared with a condition here", inst.decl.condition.span),))

    def _inner_of(self, node: Instance, comp: ast.Component) -> Instance | None:
        """The instance an `outer` component of `node` stands for (MLS 5.4): the `inner` one of the
        same name in the nearest enclosing instance, or, when there is none, one made at the top
        level from the outer declaration (with a warning, as MLS 5.4 lets a tool do); None for an
        `inner outer` one with nothing above it (it is then an inner of its own)."""
        for ancestor in self._ancestors(node):
            if ancestor.cls.is_builtin or ancestor.is_array:
                continue
            info = self.class_info(ancestor.cls)
            position = info.by_name.get(comp.name)
            if position is not None and info.components[position][0].inner:
                inner = self._hidden_inners.get((ancestor.path, comp.name)) or self.child(ancestor, comp.name)
                self._check_outer(node, comp, inner)
                return inner
        if comp.inner:
            return None
        root = self.nodes[""]
        if comp.name in root.children:
            return root.children[comp.name]
        log.warning("%s: no `inner %s` encloses `%s`: one is made at the top level from the outer "
                    "declaration (MLS 5.4)", comp.span or "", comp.name, f"{node.path}.{comp.name}".lstrip("."))
        owner = next(o for c, o, _via in self.class_info(node.cls).components if c is comp)
        created = self._make(root, replace(comp, outer=False, inner=True), owner, (), self.class_info(root.cls))
        root.children[comp.name] = created
        return created

    def _check_outer(self, node: Instance, comp: ast.Component, inner: Instance) -> None:
        """EI031 unless the outer declaration `comp` of `node` can stand for `inner` (MLS 5.4): no
        modification of it, and the inner of the same type (or a subtype) and the same sizes."""
        modified = comp.modification is not None or not node.mod.children.get(comp.name, EMPTY).empty
        if modified and not comp.inner:  # the modification of an `inner outer` one is for its inner part
            raise StructuralError("EI031", f"the outer component `{comp.name}` cannot be modified: its value "
                                  "is the inner one's (MLS 5.4)", comp.span)
        owner = next(o for c, o, _via in self.class_info(node.cls).components if c is comp)
        type_cls, base, _mods, _prefix, type_dims = self._declared_type(comp, owner)
        problem = None
        if self._enumeration_of(type_cls) != inner.enumeration:
            problem = "its enumeration type differs"
        elif base.is_builtin != inner.cls.is_builtin or (base.is_builtin and base.name != inner.cls.name):
            problem = f"it is {_kind(base)}, the inner one {_kind(inner.cls)}"
        elif not base.is_builtin and not set(self.class_info(base).by_name) <= set(self.class_info(inner.cls).by_name):
            problem = f"`{inner.cls.full_name}` is no subtype of `{base.full_name}`"
        else:
            dim_exprs = tuple(comp.dims) + tuple(comp.type_dims) + type_dims
            if len(dim_exprs) != len(inner.dims):
                problem = f"it has {len(dim_exprs)} dimension(s), the inner one {len(inner.dims)}"
            elif not any(isinstance(e, ast.Colon) for e in dim_exprs) \
                    and self._sizes(dim_exprs, node.path, owner, comp, EMPTY) != inner.dims:
                problem = f"its sizes differ from the inner one's {list(inner.dims)}"
        if problem:
            raise StructuralError("EI031", f"the outer component `{comp.name}` does not match `inner` "
                                  f"`{inner.path}`: {problem} (MLS 5.4)", comp.span,
                                  (Note("the inner declaration", inner.decl.span if inner.decl else None),))

    def _ancestors(self, node: Instance):
        """The instances enclosing `node`, innermost first (array elements' arrays skipped)."""
        parent = node.parent
        while parent is not None:
            ancestor = self.nodes.get(parent)
            if ancestor is None:
                return
            yield ancestor
            parent = ancestor.parent

    def _make(self, node: Instance, comp: ast.Component, owner: ClassRef,
              via: tuple[ast.Extends, ...], info: ClassInfo) -> Instance:
        """Instance of declaration `comp` inside `node`, with merged modifications and evaluated sizes."""
        path = f"{node.path}.{comp.name}" if node.path else comp.name
        if comp.protected or any(e.protected for e in via):
            self._check_protected_modifier(node, comp)
        mods = [node.mod.children.get(comp.name)]
        if node.mod.binding is not None and node.kind in ("record", "operator record") \
                and comp.prefix.variability != "constant":
            # `R r2 = r1`: each field bound to the value's field, over the fields' own modifiers (MLS 7.2.3)
            whole = node.mod.binding
            mods.insert(0, Mod(binding=replace(whole, fields=whole.fields + ((len(whole.index), comp.name),)),
                               span=node.mod.span))
        mods += [self._extends_mod(node.path, ext, info).children.get(comp.name) for ext in via]
        chain = [r for m in mods if m is not None for r in m.redeclare  # outermost first, as merge orders them
                 if isinstance(r.element, ast.Component)]
        chain.append(Redeclared(comp, owner, node.path))  # the effective declaration first
        self._check_redeclarations(comp, chain)
        decl, lexical = chain[0].element, chain[0].lexical
        mods += self._declaration_mods(chain)
        replaced = self._replaced_class(node, decl, lexical)
        type_cls, base, type_mods, type_prefix, type_dims = self._declared_type(
            decl, lexical, replaced[0] if replaced else None)
        if replaced and replaced[1] is not None and type_mods:  # `redeclare model M = X(k = p)`: p is seen
            redeclared = replaced[1]                               # where the redeclaration is written
            type_mods = [self.mod_from_ast(redeclared.element.body.modification, redeclared.scope,
                                           redeclared.lexical)] + type_mods[1:]
        mods += type_mods
        mod = self.merge_all(mods, comp.name)
        prefix = comp.prefix
        for replaced in chain[:-1]:  # the original's prefixes are kept (MLS 7.3.1)
            prefix = _merge_prefix(replaced.element.prefix, prefix)
        prefix = _merge_prefix(prefix, type_prefix)
        kind = type_cls.restriction if type_cls.restriction != "type" else base.restriction
        check_nesting(self.nodes, node, decl, base)
        overdetermined = node.overdetermined
        if not overdetermined:
            constraint_cls = self._equality_constraint_class(type_cls)
            if constraint_cls is not None:
                overdetermined = path
                self.equality_constraints[path] = constraint_cls
        proto = Instance(
            path, base, kind, mod,
            variability=_stronger(node.variability, prefix.variability),
            causality=prefix.causality or (node.causality if node.in_connector or node.causality else None),
            flow=prefix.flow or node.flow, stream=prefix.stream or node.stream, overdetermined=overdetermined,
            in_expandable=node.in_expandable or (node.cls.cdef is not None and node.cls.cdef.expandable),
            decl=decl, owner=lexical, parent=node.path,
            in_connector=node.in_connector or kind == "connector", enumeration=self._enumeration_of(type_cls),
        )
        dim_exprs = tuple(decl.dims or comp.dims) + tuple(decl.type_dims) + type_dims
        if not dim_exprs:
            self.budget.spend((), comp)
            self.nodes[path] = proto
            return proto
        dims = self._sizes(dim_exprs, node.path, lexical, decl, mod)
        self.budget.spend(dims, comp)
        array = replace(proto, dims=dims, children={}, elements={})
        self.nodes[path] = array
        for index in product(*[range(1, n + 1) for n in dims]):
            element_path = f"{path}[{','.join(map(str, index))}]"
            element = replace(proto, path=element_path, mod=index_mod(mod, index, dims), children={}, elements={})
            array.elements[index] = element
            self.nodes[element_path] = element
        return array

    def _declaration_mods(self, chain: list[Redeclared]) -> list[Mod]:
        """The modifications a declaration and the ones it replaced contribute, outermost first
        (MLS 7.3.2): the effective declaration's own and its constraining clause's; of each replaced
        one, its constraining clause's, or without one its own (it is the implicit constraint)."""
        mods = []
        for position, entry in enumerate(chain):
            element = entry.element
            if position == 0 or element.constraint is None:
                mods.append(self.mod_from_ast(element.modification, entry.scope, entry.lexical,
                                              final=element.final))
            if element.constraint is not None:
                mods.append(self.mod_from_ast(element.constraint.modification, entry.scope, entry.lexical))
        return mods

    def _check_redeclarations(self, comp: ast.Component, chain: list[Redeclared]) -> None:
        """MLS 7.3: each declaration in the chain (effective first, original last) replaces a
        replaceable, non-final, non-constant one, with the same visibility, and its type is a subtype
        of that one's constraining type; the original conforms to its own constraining clause."""
        if comp.constraint is not None:
            self._check_subtype(comp, chain[-1].lexical, self._constraint_type(comp, chain[-1].lexical), comp.span)
        for new, old in zip(chain, chain[1:]):
            element, replaced = new.element, old.element
            span, notes = element.span, (Note("declared here", replaced.span),)
            if replaced.final:
                raise StructuralError("EI002", f"`{comp.name}` is final and cannot be redeclared (MLS 7.3)", span,
                                      notes)
            if replaced.prefix.variability == "constant":
                raise StructuralError("EI033", f"`{comp.name}` is a constant, which cannot be redeclared "
                                      "(MLS 7.3)", span, notes)
            if new.in_body and element.protected != replaced.protected:
                raise StructuralError("EI033", f"`{comp.name}` is {'protected' if comp.protected else 'public'}: "
                                      "its redeclaration must be too (MLS 7.3)", span, notes)
            if not replaced.replaceable and not self._only_sizes(element, new.lexical, replaced, old.lexical):
                again = " again" if replaced is not comp else ""
                raise StructuralError("EI033", f"`{comp.name}` is not replaceable, so it cannot be redeclared"
                                      f"{again} (declare it `replaceable`, MLS 7.3)", span, notes)
            constraint = self._constraint_type(replaced, old.lexical)
            self._check_subtype(element, new.lexical, constraint, span)
            if element.constraint is not None:  # a new constraining type narrows the old one (MLS 7.3.2)
                new_cls, new_base, new_dims = self._constraint_type(element, new.lexical)
                problem = self._subtype_problem(new_cls, new_base, constraint[0], constraint[1])
                if problem:
                    raise StructuralError("EI034", f"the constraining type `{new_cls.full_name}` of `{comp.name}` "
                                          f"is no subtype of the one it replaces, `{constraint[0].full_name}`: "
                                          f"{problem} (MLS 7.3.2)", element.constraint.span)

    def _only_sizes(self, new: ast.Component, new_lexical: ClassRef, old: ast.Component, old_lexical) -> bool:
        """A redeclaration of a non-replaceable element that only gives sizes to its `:` dimensions
        (MLS 7.3: `redeclare Real x[2, 3]` for `Real x[:, :]`)."""
        if not any(isinstance(d, ast.Colon) for d in old.dims + old.type_dims):
            return False
        return self._declared_type(new, new_lexical)[0] is self._declared_type(old, old_lexical)[0]

    def _constraint_type(self, comp: ast.Component, owner: ClassRef):
        """(declared class, resolved base, dims of the type) a redeclaration of `comp` must conform to:
        its `constrainedby` type, else its declared type (MLS 7.3.2)."""
        if comp.constraint is None:
            type_cls, base, _mods, _prefix, type_dims = self._declared_type(comp, owner)
            return type_cls, base, type_dims
        ref = comp.constraint.type_name
        type_cls = self.world.resolve_class_ref(ref, owner, ref.span)
        base, _mods, _prefix, type_dims = self.resolve_type(type_cls, ref.span)
        return type_cls, base, type_dims

    def _check_subtype(self, new: ast.Component, lexical: ClassRef, constraint, span: Span | None) -> None:
        """EI034 unless the type of declaration `new` is a subtype of `constraint` (MLS 6.4: every
        public element of the constraining type, of a compatible type, and the same dimensions)."""
        key = ("#subtype-of", id(new), id(lexical), id(constraint[0]))
        if key in self._types:  # checked once per declaration, not per instance of it
            return
        self._types[key] = ()
        new_cls, new_base, _mods, _prefix, new_dims = self._declared_type(new, lexical)
        con_cls, con_base, con_dims = constraint
        problem = self._subtype_problem(new_cls, new_base, con_cls, con_base)
        if problem is None and len(new_dims) != len(con_dims):
            problem = f"its type has {len(new_dims)} dimension(s), the constraining type {len(con_dims)}"
        if problem:
            raise StructuralError("EI034", f"the type of `{new.name}` is no subtype of its constraining type "
                                  f"`{con_cls.full_name}`: {problem} (MLS 7.3.2)", span)

    def _subtype_problem(self, new_cls: ClassRef, new: ClassRef, con_cls: ClassRef, con: ClassRef,
                         depth: int = 0) -> str | None:
        """Why class `new` is no subtype of `con` (names and predefined types of their components), or None."""
        if _unspecified_enumeration(con_cls) and self._enumeration_of(new_cls):
            return None  # any enumeration replaces `enumeration(:)` (MLS 4.8.5.3)
        if self._enumeration_of(new_cls) != self._enumeration_of(con_cls):
            return "their enumeration types differ"
        if con.is_builtin or new.is_builtin:
            return None if new.full_name == con.full_name else f"it is {_kind(new)}, not {_kind(con)}"
        new_info, con_info = self.class_info(new), self.class_info(con)
        for comp, owner, _via in con_info.components:
            if comp.protected:
                continue
            if comp.name not in new_info.by_name:
                return f"it has no component `{comp.name}`"
            if depth < 8:
                other, other_owner, _ = new_info.components[new_info.by_name[comp.name]]
                a, b = self._declared_type(other, other_owner), self._declared_type(comp, owner)
                inner = self._subtype_problem(a[0], a[1], b[0], b[1], depth + 1)
                if inner:
                    return f"its `{comp.name}`: {inner}"
        return None

    def _check_protected_modifier(self, node: Instance, comp: ast.Component) -> None:
        """MLS §4.1: a protected element cannot be modified by the declaration of its enclosing component."""
        modification = node.decl.modification if node.decl is not None else None
        for argument in modification.arguments if modification is not None else ():
            if argument.name[0] == comp.name:
                self.error("EN006", f"`{node.path}.{comp.name}` is protected and cannot be modified here "
                           "(only in an extends clause; MLS §4.1)", argument.span)

    def _declared_type(self, comp: ast.Component, owner: ClassRef, type_cls: ClassRef | None = None):
        """(declared class, resolved base, type modifications, prefix, dims) of a declaration (cached);
        `type_cls`: the class its type name stands for when a redeclaration replaced it."""
        key = (id(comp), id(owner), id(type_cls))
        if key not in self._types:
            if type_cls is None:
                type_cls = self.world.resolve_class_ref(comp.type_name, owner, comp.type_name.span)
            self._types[key] = (type_cls, *self.resolve_type(type_cls, comp.span))
            base, type_prefix = self._types[key][1], self._types[key][3]
            for problem in restrictions.declaration_problems(comp, owner, type_cls, base, type_prefix,
                                                             self.prefix_leaves):
                self.error(problem.code, problem.message, problem.span, *problem.notes)
        return self._types[key]

    # ------------------------------------------------------------ replaceable classes

    def _replaced_class(self, node: Instance, comp: ast.Component, lexical: ClassRef):
        """(class, its redeclaration or None) when the type of `comp` in `node` names a replaceable class
        of `node`'s class that a redeclaration replaced (MLS 7.3: `C c(redeclare model Load = R)`,
        or `redeclare model Load = R;` in a class extending C); None when nothing replaced it."""
        return self._replaced_name(node, comp.type_name, lexical)

    def _replaced_name(self, node: Instance | None, ref: ast.ComponentRef, lexical: ClassRef | None):
        """(class, the redeclaration or None) that class name `ref`, written in class `lexical`, stands
        for in instance `node` when a redeclaration for that instance changed its first name; None
        when none did."""
        if ref.is_global or node is None:
            return None
        found = self.world.lookup_first(ref.parts[0].name, lexical)
        if found is None or found.cls is None:
            return None
        cls, redeclared = self._class_in_instance(node, ref.parts[0].name, found.cls)
        if cls is found.cls:
            return None
        for part in ref.parts[1:]:
            member = self.world.member(cls, part.name)
            if member is None or member.cls is None:
                raise self.world.unknown(part.name, ref.span, cls)
            cls = member.cls
        return cls, (redeclared if len(ref.parts) == 1 else None)

    def _class_in_instance(self, node: Instance, name: str, found: ClassRef):
        """(class, the redeclaration that put it there or None) that name `name`, found lexically as
        class `found`, stands for inside instance `node`: `found` unless it is a class of `node`'s
        class (or a base) that a modifier or a `redeclare` element of a subclass replaced (MLS 7.3)."""
        if node.cls.is_builtin or found.cdef is None \
                or not any(c is found.parent for c in self._hierarchy(node.cls)):
            return found, None
        current = self.world.member(node.cls, name)
        current = current.cls if current is not None and current.cls is not None else found
        if current.cdef.replaceable or found.cdef.replaceable or current is not found:
            self.instance_lookups += 1  # what the name stands for may differ between instances
        if current is not found and not current.cdef.redeclare:
            current = found  # `model extends M` without `redeclare` replaces only the inherited name
        mods = [node.mod.children.get(name)] + [self._extends_mod_in(node.path, ext, owner).children.get(name)
                                                for ext, owner in self._extends_clauses(node.cls)]
        chain = [r for r in self.merge_all(mods, name).redeclare if isinstance(r.element, ast.ClassDef)]
        redeclared = chain[0] if chain else None
        if any(current.cdef is r.element for r in chain):
            current = found  # the class-level view of an extends redeclaration: it replaces `found`
        outside = node.mod.children.get(name)
        if outside is not None and outside.redeclare and (current.cdef.protected or found.cdef.protected):
            raise StructuralError("EN006", f"`{name}` is protected and cannot be redeclared here (only in an "
                                  "extends clause; MLS §4.1)", outside.span)
        cls = self._redeclared_class(redeclared) if redeclared else current
        self._check_class_redeclaration(name, cls, current, found, redeclared)
        classes = [self._redeclared_class(r) for r in chain] + [current]
        for new, old in zip(classes, classes[1:]):  # each redeclaration conforms to the one it replaces
            self._check_class_subtype(new, old)
        return cls, redeclared

    def class_seen_from(self, ref: ast.ComponentRef, scope: str | None, lexical: ClassRef | None) -> ClassRef | None:
        """The class `ref` names seen from class `lexical` in instance `scope` (its first name perhaps
        redeclared for that instance: `Medium.density`); None when there is none."""
        replaced = self._replaced_name(self.nodes.get(scope) if scope is not None else None, ref, lexical)
        return replaced[0] if replaced else self.world.resolve_class_ref(ref, lexical, ref.span, quiet=True)

    def _check_class_redeclaration(self, name: str, cls: ClassRef, current: ClassRef, original: ClassRef,
                                   redeclared: Redeclared | None) -> None:
        """EI002/EI033 for a modifier redeclaring a final or non-replaceable class; EI034 unless `cls`
        is a subtype of the constraining type of every definition it replaces (MLS 7.3.2)."""
        if redeclared is not None and current.cdef.final:
            raise StructuralError("EI002", f"`{name}` is final and cannot be redeclared (MLS 7.3)",
                                  redeclared.element.span, (Note("declared final here", current.cdef.span),))
        if redeclared is not None and not current.cdef.replaceable:
            raise StructuralError("EI033", f"`{name}` is not replaceable, so it cannot be redeclared (declare it "
                                  "`replaceable`, MLS 7.3)", redeclared.element.span,
                                  (Note("declared here", current.cdef.span),))
        for replaced in dict.fromkeys((current, original)):  # the one in use conforms to each one it replaces
            if replaced.cdef.constraint is not None or replaced is not cls:
                self._check_class_subtype(cls, replaced)

    def _check_class_subtype(self, cls: ClassRef, replaced: ClassRef) -> None:
        key = ("#subtype", id(cls), id(replaced))
        if key in self._types:
            return
        self._types[key] = ()
        constraint = replaced.cdef.constraint
        if constraint is not None:
            con_cls = self.world.resolve_class_ref(constraint.type_name, replaced.parent, constraint.type_name.span)
        else:
            con_cls = replaced
        con_base, _mods, _prefix, con_dims = self.resolve_type(con_cls, replaced.cdef.span)
        base, _mods, _prefix, dims = self.resolve_type(cls, cls.cdef.span if cls.cdef else None)
        if isinstance(cls.cdef.body, ast.ShortClassBody):  # `type T = Real3[2]`: the dims of what it extends
            dims = dims[len(cls.cdef.body.dims):]
        problem = self._subtype_problem(cls, base, con_cls, con_base)
        if problem is None and len(dims) != len(con_dims):
            problem = f"it has {len(dims)} dimension(s), the constraining type {len(con_dims)}"
        if problem:
            raise StructuralError("EI034", f"`{cls.full_name}` is no subtype of the constraining type "
                                  f"`{con_cls.full_name}` of `{replaced.name}`: {problem} (MLS 7.3.2)",
                                  cls.cdef.span if cls.cdef else replaced.cdef.span)

    def _redeclared_class(self, redeclared: Redeclared) -> ClassRef:
        """The class a `redeclare model M = X` written in a modification defines (its names resolve
        where it is written); one ClassRef per redeclaration. A plain alias `package Medium = Medium`
        is the class its name stands for in the instance where it is written (itself perhaps
        redeclared there: the MSL's medium passed down a hierarchy)."""
        key = ("#redeclared", id(redeclared.element), redeclared.scope)
        if key not in self._types:
            element, lexical = redeclared.element, redeclared.lexical
            alias = self._alias_in_instance(element, redeclared.scope, lexical)
            self._types[key] = alias or ClassRef(element, f"{lexical.full_name}.{element.name}", lexical)
        return self._types[key]

    def _alias_in_instance(self, element: ast.ClassDef, scope: str | None, lexical: ClassRef) -> ClassRef | None:
        body = element.body
        if not isinstance(body, ast.ShortClassBody) or body.modification is not None or body.dims \
                or body.literals or body.unspecified or body.base.is_global or body.prefix != ast.TypePrefix():
            return None
        replaced = self._replaced_name(self.nodes.get(scope) if scope is not None else None, body.base, lexical)
        return replaced[0] if replaced else None

    def _hierarchy(self, cls: ClassRef) -> list[ClassRef]:
        """`cls` and all its base classes (extends followed, short classes too; cached)."""
        key = ("#hierarchy", id(cls))
        if key not in self._types:
            self._types[key] = self._bases_of(cls)
        return self._types[key]

    def _bases_of(self, cls: ClassRef) -> list[ClassRef]:
        out, stack = [], [cls]
        while stack and len(out) < 1000:
            current = stack.pop()
            if current.is_builtin or any(c is current for c in out):
                continue
            out.append(current)
            base = self.world.short_base(current)
            if base is not None:
                stack.append(base)
            stack.extend(reversed([self.world.resolve_base(e, current, quiet=True) or BUILTINS["Real"]
                                   for e in current.elements() if isinstance(e, ast.Extends)]))
        return out

    def _extends_clauses(self, cls: ClassRef) -> list[tuple[ast.Extends, ClassRef]]:
        """(extends clause, class holding it) through the hierarchy of `cls`, outermost first."""
        return [(e, c) for c in self._hierarchy(cls) for e in c.elements() if isinstance(e, ast.Extends)]

    def _extends_mod_in(self, path: str, ext: ast.Extends, owner: ClassRef) -> Mod:
        key = (path, id(ext))
        if key not in self._extends_mods:
            self._extends_mods[key] = self.mod_from_ast(ext.modification, path, owner)
        return self._extends_mods[key]

    def _equality_constraint_class(self, cls: ClassRef) -> ClassRef | None:
        """The class along the type chain of `cls` that declares `equalityConstraint` (MLS 9.4), or None."""
        for _ in range(64):
            if cls is None or cls.cdef is None:
                return None
            found = self.world.member(cls, "equalityConstraint")  # cached per class: this runs per component
            if found is not None and found.cls is not None:
                return cls
            extended = _type_extends(cls)
            cls = self.world.resolve_base(extended, cls, quiet=True) if extended is not None \
                else self.world.short_base(cls)
        return None

    def _literals(self, cls: ClassRef) -> np.ndarray | None:
        """The literals of enumeration type `cls` (through short classes) as an array, or None."""
        name = self._enumeration_of(cls)
        while name and cls.full_name != name:
            cls = self.world.short_base(cls)
        if not name:
            return None
        literals = cls.cdef.body.literals
        out = np.empty(len(literals), dtype=object)
        for k, literal in enumerate(literals):
            out[k] = symbolic.EnumLiteral(name, k + 1, literal)
        return out

    def _enumeration_of(self, cls: ClassRef | None) -> str:
        """The enumeration a declared type is (through short classes `type F = E`), or ""."""
        for _ in range(64):  # a short-class cycle is reported by resolve_type
            if cls is None or cls.cdef is None or not isinstance(cls.cdef.body, ast.ShortClassBody):
                return ""
            if cls.cdef.body.literals:
                return cls.full_name
            cls = self.world.short_base(cls)
        return ""

    def prefix_leaves(self, cls: ClassRef, visiting: frozenset = frozenset()) -> list:
        """(dotted name, prefixes merged along the path) of every primitive variable declared in `cls`."""
        if cls.is_builtin or id(cls) in visiting:
            return []
        if id(cls) in self._leaves:
            return self._leaves[id(cls)]
        leaves = []
        for comp, owner, _via in self.class_info(cls).components:
            found = self.guarded(lambda c=comp, o=owner: self._declared_type(c, o))
            if found is None:
                continue
            base, prefix = found[1], _merge_prefix(comp.prefix, found[3])
            if base.is_builtin:
                leaves.append((comp.name, prefix))
            else:
                leaves += [(f"{comp.name}.{name}", _merge_prefix(prefix, inner))
                           for name, inner in self.prefix_leaves(base, visiting | {id(cls)})]
        self._leaves[id(cls)] = leaves
        return leaves

    def _extends_mod(self, path: str, ext: ast.Extends, info: ClassInfo) -> Mod:
        return self._extends_mod_in(path, ext, info.extends_owner.get(id(ext), info.cls))

    def _sizes(self, dim_exprs, scope: str, owner: ClassRef, comp: ast.Component, mod: Mod) -> tuple[int, ...]:
        """Evaluated array sizes; a `:` takes its size from the binding (`parameter Real b[:] = {1, 2}`)."""
        shape = None
        if any(isinstance(e, ast.Colon) for e in dim_exprs):
            if mod.binding is None:
                raise StructuralError("EI004", f"`{comp.name}` has a `:` size but no binding to take it from",
                                      comp.span)
            value = self._shape_value(mod.binding, f"the size of `{comp.name}`")
            shape = value.shape if isinstance(value, np.ndarray) else ()
            if len(shape) < len(dim_exprs):
                raise StructuralError("EI008", f"the binding of `{comp.name}` has {len(shape)} dimension(s), "
                                      f"the declaration {len(dim_exprs)}", mod.binding.expr.span)
        return tuple(shape[position] if isinstance(e, ast.Colon) else self._size(e, scope, owner, comp.name)
                     for position, e in enumerate(dim_exprs))

    def _shape_value(self, binding: BoundExpr, what: str):
        """The binding's value, or, when it reads variables, the binding with those variables as
        symbols: only its shape matters (`Boolean ab[:] = b1 and b2`, MLS 10.1)."""
        try:
            return self.bound_value(binding, what)
        except StructuralError as err:
            if err.diagnostic.code != "EI003" or self._symbolic_leaves:
                raise
        self._symbolic_leaves = True
        try:
            return self.bound_value(binding, what)
        finally:
            self._symbolic_leaves = False

    def _size(self, expr: ast.Expr, scope: str, owner: ClassRef, name: str) -> int:
        value = self.evaluate(expr, scope, owner, {}, f"the size of `{name}`")
        if isinstance(value, np.ndarray) and value.ndim == 1 and value.size \
                and all(isinstance(v, symbolic.EnumLiteral) for v in value):
            return value.size  # `Real x[E]`: one element per literal (MLS 10.1)
        size = _as_int(value)
        if size is None or size < 0:
            raise StructuralError("EI004", f"the size of `{name}` must be a non-negative integer, got `{value}`",
                                  expr.span)
        return size

    # ------------------------------------------------------------ name resolution

    def locate(self, ref: ast.ComponentRef, scope: str | None, lexical: ClassRef | None,
               loop: dict, index_value, connect: bool = False) -> object:
        """What `ref` names: an Instance, an array of Instances, a loop value, or a package constant (Found).

        `index_value(expr, end)` evaluates a subscript to an integer (or an array of them).
        `connect`: the name is an argument of a `connect` (the only use of a conditional component).
        """
        first = ref.parts[0]
        if not ref.is_global and first.name in loop and len(ref.parts) == 1 and not first.subscripts:
            return loop[first.name]
        node = self.nodes.get(scope) if scope is not None and not ref.is_global else None
        if node is not None:
            target = self.child(node, first.name)
            if target is not None:
                return self._walk(target, ref.parts, ref, index_value, connect)
            path = f"{node.path}.{first.name}" if node.path else first.name
            if path in self.absent:
                raise self._absent(path, ref, connect)
        found = self.world.lookup_first(first.name, None if ref.is_global else lexical)
        if found is None:
            extra = list(node.children) if node is not None else []
            extra += list(loop)
            raise self.world.unknown(first.name, ref.span, None, lexical, extra)
        if found.cls is not None and node is not None:  # `Medium.cp` with Medium redeclared for this instance
            cls, _redeclared = self._class_in_instance(node, first.name, found.cls)
            if cls is not found.cls:
                found = Found(cls=cls)
        return self._walk_class(found, ref, scope, index_value)

    def _walk(self, target, parts, ref: ast.ComponentRef, index_value, connect: bool = False):
        """Follow the parts of `ref` below the instance (or array of instances) `target`."""
        for position, part in enumerate(parts):
            if position > 0:
                target = _map_instances(lambda inst, n=part.name: self._member(inst, n, ref, connect), target)
            else:
                self._check_unconditional(target, ref, connect)
            if part.subscripts:
                target = _map_instances(lambda inst, p=part: self._subscript(inst, p, ref, index_value), target)
        return target

    def _member(self, inst: Instance, name: str, ref: ast.ComponentRef, connect: bool = False) -> Instance:
        if inst.is_array:  # `m.s` of an array of components is the array of the elements' `s`
            out = np.empty(inst.dims, dtype=object)
            for index, element in inst.elements.items():
                out[tuple(i - 1 for i in index)] = self._member(element, name, ref, connect)
            return out
        found = self.child(inst, name)
        if found is None and f"{inst.path}.{name}" in self.absent:
            raise self._absent(f"{inst.path}.{name}", ref, connect)
        if found is not None:
            self._check_unconditional(found, ref, connect)
        if found is not None and self._protected(inst, name):
            raise StructuralError("EN006", f"`{inst.path}.{name}` is protected: it can be used only inside "
                                  f"`{inst.cls.full_name}` (MLS §4.1)", ref.span)
        if found is None:
            names = [] if inst.cls.is_builtin else [c[0].name for c in self.class_info(inst.cls).components]
            suggestions = [f"{inst.path}.{s}" for s in closest(name, names)]
            notes = (Note(f"did you mean {' or '.join(f'`{s}`' for s in suggestions)}?"),) if suggestions else ()
            raise StructuralError("EN001", f"`{inst.path}` has no component `{name}`", ref.span, notes)
        return found

    def _protected(self, inst: Instance, name: str) -> bool:
        """Whether component `name` of `inst` is protected: declared so, or inherited by a protected extends."""
        info = self.class_info(inst.cls)
        if name not in info.by_name:
            return False  # a member a connect added to an expandable connector
        comp, _owner, via = info.components[info.by_name[name]]
        return comp.protected or any(e.protected for e in via)

    def _subscript(self, inst: Instance, part: ast.RefPart, ref: ast.ComponentRef, index_value):
        if not inst.is_array:
            raise StructuralError("EF102", f"`{inst.path}` is not an array but is subscripted", ref.span)
        if len(part.subscripts) != len(inst.dims):
            raise StructuralError("EF102", f"`{inst.path}` has {len(inst.dims)} dimension(s), "
                                  f"subscripted with {len(part.subscripts)}", ref.span)
        picks = []
        for sub, size in zip(part.subscripts, inst.dims):
            if isinstance(sub, ast.Colon):
                picks.append(list(range(1, size + 1)))
                continue
            value = index_value(sub, size)
            picks.append(value)
        for pick, size in zip(picks, inst.dims):
            for i in (pick if isinstance(pick, list) else [pick]):
                if not 1 <= i <= size:
                    raise StructuralError("EF103", f"index {i} out of range 1:{size} for `{inst.path}`", ref.span)
        if all(isinstance(p, int) for p in picks):
            return inst.elements[tuple(picks)]
        shape = [len(p) for p in picks if isinstance(p, list)]
        out = np.empty(shape, dtype=object)
        for flat_index in np.ndindex(*shape):
            it = iter(flat_index)
            index = tuple(p[next(it)] if isinstance(p, list) else p for p in picks)
            out[flat_index] = inst.elements[index]
        return out

    def _walk_class(self, found: Found, ref: ast.ComponentRef, scope: str | None, index_value=None):
        """A dotted name through classes down to a constant: `Modelica.Constants.pi`, `Pkg.K[2]`
        (a subscripted constant is returned as its element's value)."""
        parts = ref.parts
        position = 0
        while found.cls is not None:
            self.check_used(found.cls)
            position += 1
            if position >= len(parts):
                literals = self._literals(found.cls)
                if literals is not None:  # an enumeration type as a value: its literals (`for e in E`)
                    return Found(literal=literals)
                raise StructuralError("EN003", f"`{ref.dotted}` is a class, not a value", ref.span)
            member = self.world.member(found.cls, parts[position].name)
            if member is None:
                raise self.world.unknown(parts[position].name, ref.span, found.cls)
            self.world.check_composite(found.cls, parts[position].name, ref.span)
            found = member
        if position != len(parts) - 1 or (parts[position].subscripts and index_value is None):
            raise StructuralError("EN003", f"only constants of packages can be referenced: `{ref.dotted}`",
                                  ref.span)
        if not parts[position].subscripts:
            return found
        return self._constant_element(self.constant_value(found, ref), parts[position], ref, index_value)

    def _constant_element(self, value, part: ast.RefPart, ref: ast.ComponentRef, index_value):
        """`K[i]`, `M[:, 2]` of a package constant's value."""
        if not isinstance(value, np.ndarray) or value.ndim != len(part.subscripts):
            raise StructuralError("EF102", f"`{ref.dotted}` has {np.ndim(value)} dimension(s), subscripted "
                                  f"with {len(part.subscripts)}", ref.span)
        picks = []
        for sub, size in zip(part.subscripts, value.shape):
            pick = list(range(1, size + 1)) if isinstance(sub, ast.Colon) else index_value(sub, size)
            for i in pick if isinstance(pick, list) else [pick]:
                if not 1 <= i <= size:
                    raise StructuralError("EF103", f"index {i} out of range 1:{size} for `{ref.dotted}`", ref.span)
            picks.append(pick)
        grid = value[np.ix_(*[[i - 1 for i in (p if isinstance(p, list) else [p])] for p in picks])]
        shape = [len(p) for p in picks if isinstance(p, list)]  # a scalar subscript drops its dimension
        return grid.reshape(shape) if shape else grid.flat[0]

    # ------------------------------------------------------------ evaluation

    def evaluate(self, expr: ast.Expr, scope: str | None, lexical: ClassRef | None,
                 loop: dict, what: str):
        """Evaluate `expr` to a value known while flattening (numbers, arrays of numbers, strings)."""
        def resolve(ref: ast.ComponentRef):
            target = self.locate(ref, scope, lexical, loop, lambda e, end: self._index(e, scope, lexical, loop, end))
            return self.value_of_target(target, ref, what)

        self._shape_refs.update(_shape_references(expr))
        try:
            value = symbolic.to_symbolic(expr, resolve, call=self._structural_call(scope, lexical, what))
        except symbolic.SymbolicError as err:
            raise StructuralError(err.code if err.code != "EF101" else "EI005", err.message, err.span) from err
        return value

    def _structural_call(self, scope, lexical, what):
        def call(node: ast.Call, args, named):
            from .functions import call_function  # functions build on this module
            return call_function(self, node, args, named, lexical, structural=True, scope=scope)
        return call

    def _index(self, expr: ast.Expr, scope, lexical, loop, end: int):
        """A subscript's value: an int, or a list of ints for a range or array subscript."""
        def resolve(ref):
            target = self.locate(ref, scope, lexical, loop, lambda e, n: self._index(e, scope, lexical, loop, n))
            return self.value_of_target(target, ref, "a subscript")
        try:
            value = symbolic.to_symbolic(expr, resolve, end=end, call=self._structural_call(scope, lexical, "a subscript"))
        except symbolic.SymbolicError as err:
            raise StructuralError("EI005", err.message, err.span) from err
        if isinstance(value, np.ndarray):
            return [_as_int(v) for v in value.flat]
        index = _as_int(value)
        if index is None:
            raise StructuralError("EI003", f"a subscript must be an integer known while flattening, got `{value}`",
                                  expr.span)
        return index

    def value_of_target(self, target, ref: ast.ComponentRef, what: str):
        """The known value of a located name: parameters and constants evaluated, loop values as they are."""
        if isinstance(target, Found):
            return target.literal if target.literal is not None else self.constant_value(target, ref)
        if isinstance(target, np.ndarray):
            return symbolic._elementwise(lambda inst: self.value_of_target(inst, ref, what), target)
        if isinstance(target, Instance):
            if target.is_array:
                out = np.empty(target.dims, dtype=object)
                for index, element in target.elements.items():
                    out[tuple(i - 1 for i in index)] = self.value_of_target(element, ref, what)
                return out
            return self.leaf_value(target, ref, what)
        return target

    def leaf_value(self, leaf: Instance, ref: ast.ComponentRef, what: str):
        """The value of parameter or constant `leaf` (its binding evaluated in the binding's scope)."""
        if not leaf.cls.is_builtin:
            raise StructuralError("EI003", f"`{leaf.path}` is not a scalar value ({what})", ref.span)
        if leaf.variability not in ("parameter", "constant"):
            if self._symbolic_leaves:  # a shape is wanted (`_shape_value`): the variable as a symbol
                return symbolic.var(leaf.path)
            raise StructuralError(
                "EI003", f"`{leaf.path}` is not a parameter, but {what} must be known while flattening",
                ref.span, (Note(f"`{leaf.path}` is declared here", leaf.span),))
        if leaf.path in self._values:
            return self._values[leaf.path]
        if id(ref) not in self._shape_refs:  # size(a, 1) reads a's values, but only its shape counts
            self.evaluated.setdefault(leaf.path, what)
        if leaf.path in self._evaluating:
            chain = " -> ".join(self._evaluating[self._evaluating.index(leaf.path):] + [leaf.path])
            raise StructuralError("EI006", f"parameter binding cycle: {chain}", ref.span)
        binding = leaf.mod.binding
        if binding is None:
            value = self._default_value(leaf, ref, what)
        else:
            self._evaluating.append(leaf.path)
            try:
                value = self.bound_value(binding, what)
            finally:
                self._evaluating.pop()
        if not self._symbolic_leaves:  # a value over variables is no parameter's value
            self._values[leaf.path] = value
        return value

    def _default_value(self, leaf: Instance, ref, what: str):
        start = leaf.mod.children.get("start")
        if start is not None and start.binding is not None and leaf.variability == "parameter":
            return self.bound_value(start.binding, what)
        raise StructuralError("EI007", f"parameter `{leaf.path}` has no value, but {what} needs it", ref.span,
                              (Note(f"`{leaf.path}` is declared here", leaf.span),))

    def bound_value(self, binding: BoundExpr, what: str):
        """Evaluate a binding and pick its element (`binding.index`)."""
        value = self.evaluate(binding.expr, binding.scope, binding.lexical, {}, what)
        if binding.fields:
            from .records import pick_bound  # records builds on this module

            return pick_bound(value, binding, binding.expr.span)
        return pick_element(value, binding.index, binding.expr.span, binding.shape)

    def constant_value(self, found: Found, ref: ast.ComponentRef):
        """The value of a constant declared in a package (Modelica.Constants.pi)."""
        comp = found.component
        key = f"#{found.owner.full_name}.{comp.name}"
        if key in self._values:
            return self._values[key]
        if comp.prefix.variability not in ("constant", "parameter"):
            raise StructuralError("EN003", f"`{ref.dotted}` is not a constant", ref.span)
        binding = comp.modification.binding if comp.modification is not None else None
        if binding is None:
            raise StructuralError("EI007", f"constant `{ref.dotted}` has no value", ref.span)
        value = self.evaluate(binding, None, found.owner, {}, f"constant `{ref.dotted}`")
        self._values[key] = value
        return value


def pick_element(value, index: tuple[int, ...], span: Span | None = None, shape: tuple[int, ...] = ()):
    """Element `index` (1-based) of an array value; a scalar stands for every element. `shape`, when
    given, the declared sizes the value's leading sizes must equal."""
    if not index or not isinstance(value, np.ndarray):
        return value
    if value.ndim < len(index):
        raise StructuralError("EI008", f"binding has {value.ndim} dimension(s), the declaration {len(index)}", span)
    if shape and value.shape[:len(shape)] != shape:
        raise StructuralError("EI008", f"the binding is an array of size {list(value.shape)}, the declaration "
                              f"{list(shape)} (MLS 10.1)", span)
    try:
        return value[tuple(i - 1 for i in index)]
    except IndexError as err:
        raise StructuralError("EI008", f"binding of shape {value.shape} does not match the declared size",
                              span) from err


def modifier_mod(modifiers: dict[str, float], cls: ClassRef) -> Mod:
    """The Mod of `Model(a.b = 2, n = 3)`: one nested modification per dotted name."""
    merged: dict[str, Mod] = {}
    for name, value in modifiers.items():
        number = float(value)
        literal = ast.Number(int(number), True) if number.is_integer() and abs(number) < 2**62 else ast.Number(number)
        mod = Mod(binding=BoundExpr(literal, "", cls))
        parts = name.split(".")
        for part in reversed(parts[1:]):
            mod = Mod(children={part: mod})
        merged[parts[0]] = _merge_children(merged.get(parts[0]), mod)
    return Mod(children=merged)


def _merge_children(first: Mod | None, second: Mod) -> Mod:
    if first is None:
        return second
    children = dict(first.children)
    for key, child in second.children.items():
        children[key] = _merge_children(children.get(key), child)
    return Mod(second.binding or first.binding, children)


def index_mod(mod: Mod, index: tuple[int, ...], dims: tuple[int, ...]) -> Mod:
    """The modification of element `index` of an array of size `dims`: `each` parts as they are,
    the others subscripted."""
    if mod.empty:
        return mod
    binding = mod.binding
    if binding is not None and not mod.each:
        binding = replace(binding, index=binding.index + index, shape=binding.shape + dims)
    # an `each` child applies whole to every element, then its own arrays index it as usual
    children = {k: (replace(c, each=False) if c.each else index_mod(c, index, dims)) for k, c in mod.children.items()}
    return Mod(binding, children, mod.each, mod.final, mod.span, mod.redeclare)


def _map_instances(fn, target):
    if isinstance(target, np.ndarray):
        results = [fn(t) for t in target.flat]
        if results and isinstance(results[0], np.ndarray):
            return np.stack(results).reshape(target.shape + results[0].shape)
        out = np.empty(target.shape, dtype=object)
        for i, r in zip(np.ndindex(*target.shape), results):
            out[i] = r
        return out
    return fn(target)


def _type_extends(cls: ClassRef) -> ast.Extends | None:
    """The one `extends` of a long `type` class that declares no components (its other elements are
    classes, e.g. an `equalityConstraint` function): such a type is its base, as a short class is."""
    if cls.cdef is None or cls.cdef.restriction != "type" or not isinstance(cls.cdef.body, ast.LongClassBody):
        return None
    body = cls.cdef.body
    extends = [e for e in body.elements if isinstance(e, ast.Extends)]
    if len(extends) != 1 or any(isinstance(e, ast.Component) for e in body.elements) or body.equations:
        return None
    return extends[0]


def _unspecified_enumeration(cls: ClassRef) -> bool:
    return cls.cdef is not None and isinstance(cls.cdef.body, ast.ShortClassBody) and cls.cdef.body.unspecified


def _with_redeclarations(ext: ast.Extends, base: ClassInfo, redeclarations: dict) -> ast.Extends:
    """`extends A; redeclare B a;` is `extends A(redeclare B a);` for the elements that A has (MLS 7.3)."""
    own = [ast.Redeclaration(e, in_body=True, span=e.span) for name, e in redeclarations.items() if name in base.by_name]
    if not own:
        return ext
    modification = ext.modification or ast.Modification(span=ext.span)
    return replace(ext, modification=replace(modification, arguments=modification.arguments + tuple(own)))


def _merge_prefix(outer: ast.TypePrefix, inner: ast.TypePrefix) -> ast.TypePrefix:
    return ast.TypePrefix(
        flow=outer.flow or inner.flow,
        variability=_stronger(outer.variability, inner.variability),
        causality=outer.causality or inner.causality,
        stream=outer.stream or inner.stream,
    )


_VARIABILITY_ORDER = {None: 0, "discrete": 1, "parameter": 2, "constant": 3}


def _stronger(a: str | None, b: str | None) -> str | None:
    """The more constant of two variabilities (a parameter record's fields are parameters)."""
    return a if _VARIABILITY_ORDER[a] >= _VARIABILITY_ORDER[b] else b


def _as_int(value) -> int | None:
    try:
        number = float(value)
    except (TypeError, RuntimeError, ValueError):
        return None
    return int(number) if number.is_integer() else None


def _kind(cls: ClassRef) -> str:
    return f"a {cls.name}" if cls.is_builtin else f"of class `{cls.full_name}`"


def _location(diag: Diagnostic) -> tuple:
    span = diag.span
    return (span.file, span.line, span.col) if span else ("", 0, 0)


__all__ = [
    "ATTRIBUTES", "BoundExpr", "ClassInfo", "Instance", "InstanceTree", "Instantiator", "Mod",
    "StructuralError", "index_mod", "instantiate", "pick_element",
]


def _shape_references(expr) -> list[int]:
    """ids of the component references that are the first argument of a `size` or `ndims` call in
    `expr`: evaluating such a call reads the array's values, but only its shape is used."""
    found, stack = [], [expr]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Call) and node.func.dotted in ("size", "ndims") and node.args \
                and isinstance(node.args[0], ast.ComponentRef):
            found.append(id(node.args[0]))
        if isinstance(node, (tuple, list)):
            stack.extend(node)
        elif hasattr(node, "__dataclass_fields__"):
            stack.extend(getattr(node, name) for name in node.__dataclass_fields__)
    return found
