"""The static rules of Modelica classes and declarations (MLS chapters 4, 7 and 9), as located errors.

Run on the classes and declarations a model actually uses (an unused class is not analysed
beyond parsing), while instantiating:

- `class_problems`: reserved names (§4.8: no element may be called `Real`, `Integer`,
  `Boolean` or `String`), double declarations (§4.2), the rules of the specialized classes
  (§4.6: no equations or protected elements in connectors and records, no `input`, `output`
  or `flow` in records, only classes and constants in packages), the kinds of base class each
  kind may extend (§7.1.3), a base that is a predefined type, an array or a prefixed short
  class combined with other elements (§4.5.2), and `time` in a connector or record (§3.6.7);
- `declaration_problems`: an instance of a partial class (§4.4.2), a component named as its
  type, type prefixes on a component whose class cannot take them, `flow` on a non-Real type
  and prefixes repeated inside a structured component (§4.4.2.2), connector components
  declared `parameter` or `constant` (§9.3), connectors of a block without input/output (§4.6);
- `connector_problems`: the balance of each connector class used (§9.3.1): as many flow
  variables as potential ones (neither flow, input, output, parameter nor constant), counted
  after expanding records and arrays. Connectors without flow variables (signal buses) and
  overdetermined connectors (a record with `equalityConstraint`) are not counted.

Codes: EI020 reserved name, EI021 specialized-class rule, EI022 kind of base class, EI023
special base combined with other elements, EI024 double declaration, EI025 partial class
instantiated, EI026 type prefix not allowed, EI027 parameter or constant connector, EI028
`time` outside models and blocks, EI029 an element modified twice (§7.2.4), EF020 unbalanced
connector.
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass

from ..lang import ast
from ..lang.diagnostics import CompileError, Diagnostic, Note
from .lookup import BUILTIN_TYPES, ClassRef, ClassWorld

BASE_KINDS = {
    "package": {"package"},
    "function": {"function"},
    "type": {"type"},
    "record": {"record"},
    "connector": {"type", "record", "connector"},
    "block": {"record", "block"},
    "model": {"record", "block", "model"},
}
"""MLS §7.1.3: the kinds of base class each kind of class may extend (`class` is not restricted)."""

PREFIXABLE = ("type", "record", "connector", "class")
"""Kinds of class whose components may carry type prefixes (§4.4.2.2; `class` is left free)."""


def _error(code: str, message: str, span, *notes: Note) -> Diagnostic:
    return Diagnostic(code, message, span, tuple(notes))


# ---------------------------------------------------------------- classes


def class_problems(world: ClassWorld, cls: ClassRef) -> list[Diagnostic]:
    """The rules a used class breaks by its own declarations (see the module docstring)."""
    if cls.cdef is None:
        return []
    problems = _reserved_names(cls) + _double_declarations(cls) + _specialized_rules(cls) + _enumeration_literals(cls)
    return problems + _base_problems(world, cls) + _time_problems(cls)


def _reserved_names(cls: ClassRef) -> list[Diagnostic]:
    named = [(e.name, e.span) for e in cls.elements() if isinstance(e, (ast.ClassDef, ast.Component))]
    if cls.parent is None or cls.name in BUILTIN_TYPES:
        named.append((cls.name, cls.cdef.span))
    return [_error("EI020", f"`{name}` is the name of a predefined type and cannot name an element (MLS §4.8)",
                   span) for name, span in named if name in BUILTIN_TYPES]


ATTRIBUTE_NAMES = ("min", "max", "start", "fixed", "quantity")
"""Attributes of an enumeration type: no literal may be called so (MLS 4.8.5.1)."""


def _enumeration_literals(cls: ClassRef) -> list[Diagnostic]:
    body = cls.cdef.body
    literals = body.literals if isinstance(body, ast.ShortClassBody) else ()
    problems = [_error("EI030", f"the literal `{name}` of `{cls.name}` is the name of an attribute of an "
                       "enumeration (MLS 4.8.5.1)", cls.cdef.span) for name in literals if name in ATTRIBUTE_NAMES]
    repeated = sorted({name for name in literals if literals.count(name) > 1})
    return problems + [_error("EI030", f"the literal `{name}` is written twice in `{cls.name}` (MLS 4.8.5)",
                              cls.cdef.span) for name in repeated]


def _double_declarations(cls: ClassRef) -> list[Diagnostic]:
    seen: dict[str, ast.Node] = {}
    problems = []
    for element in cls.elements():
        if not isinstance(element, (ast.ClassDef, ast.Component)):
            continue
        if element.name in seen:
            problems.append(_error("EI024", f"`{element.name}` is declared twice in `{cls.full_name}` (MLS §4.2)",
                                   element.span, Note("first declared here", seen[element.name].span)))
        else:
            seen[element.name] = element
    return problems


def _specialized_rules(cls: ClassRef) -> list[Diagnostic]:
    """MLS §4.6: what connectors, records, packages and functions may not contain."""
    kind, body = cls.cdef.restriction, cls.cdef.body
    if kind not in ("connector", "record", "package", "function") or not isinstance(body, ast.LongClassBody):
        return []
    if kind == "function":  # its variables are its interface and locals: none can be absent (MLS 12.2)
        return [_error("EI021", f"a function cannot have conditional components (`{e.name} if ...`, MLS §12.2)",
                       e.condition.span) for e in body.elements if isinstance(e, ast.Component) and e.condition]
    problems = []
    if kind in ("connector", "record"):
        for section in body.equations + body.algorithms:
            what = "equations" if isinstance(section, ast.EquationSection) else "algorithms"
            problems.append(_error("EI021", f"a {kind} cannot have {what} (MLS §4.6)", section.span))
    for element in body.elements:
        problems += _element_rule(kind, element)
    return problems


def _element_rule(kind: str, element) -> list[Diagnostic]:
    if kind in ("connector", "record") and element.protected and not isinstance(element, ast.Import):
        return [_error("EI021", f"a {kind} cannot have protected elements (MLS §4.6)", element.span)]
    if not isinstance(element, ast.Component):
        return []
    prefix = element.prefix
    if kind in ("connector", "record") and (element.inner or element.outer):
        word = "inner" if element.inner else "outer"
        return [_error("EI021", f"a {kind} cannot have `{word}` components (MLS §4.6)", element.span)]
    if kind == "record" and (prefix.flow or prefix.causality):
        word = "flow" if prefix.flow else prefix.causality
        return [_error("EI021", f"a record cannot have `{word}` components (MLS §4.6)", element.span)]
    if kind == "package" and prefix.variability != "constant":
        return [_error("EI021", f"a package holds only classes and constants (MLS §4.6); "
                       f"`{element.name}` is not a constant", element.span)]
    return []


def _base_problems(world: ClassWorld, cls: ClassRef) -> list[Diagnostic]:
    """MLS §7.1.3 (kinds of base class) and §4.5.2 (special bases stand alone)."""
    extends = [e for e in cls.elements() if isinstance(e, ast.Extends)]
    components = [e for e in cls.elements() if isinstance(e, ast.Component)]
    problems = []
    for element in extends:
        base = world.resolve_base(element, cls, quiet=True)
        if base is None:
            continue  # reported where the class is collected
        allowed = BASE_KINDS.get(cls.cdef.restriction)
        if allowed is not None and base.restriction != "class" and base.restriction not in allowed:
            problems.append(_error("EI022", f"a {cls.cdef.restriction} cannot extend a {base.restriction} "
                                   f"(`{base.full_name}`; MLS §7.1.3)", element.span))
        if base.cdef is not None and base.cdef.replaceable and not element.inherited:  # class extends: its own rule
            problems.append(_error("EI033", f"`extends {element.base.dotted}`: a base class cannot be replaceable "
                                   "(MLS 7.1.4: it would change with a redeclaration)", element.span))
        problems += _inherited_class_clashes(world, cls, base)
        special = _special_base(world, base)
        if special and (len(extends) > 1 or components):
            problems.append(_error("EI023", f"`{cls.full_name}` extends {special} and so may have no other "
                                   "components or base classes (MLS §4.5.2)", element.span))
    return problems


def _inherited_class_clashes(world: ClassWorld, cls: ClassRef, base: ClassRef) -> list[Diagnostic]:
    """MLS §7.3: a class declared locally and inherited from `base` must be the same definition."""
    problems = []
    for element in cls.elements():
        if not isinstance(element, ast.ClassDef) or base.is_builtin:
            continue
        found = world.member(base, element.name)
        if element.redeclare or element.extends_inherited:
            problems += _class_redeclaration_problems(element, found)
        elif found is not None and found.cls is not None and found.cls.cdef not in (None, element):
            problems.append(_error("EI024", f"`{element.name}` is declared here and inherited from "
                                   f"`{base.full_name}` with a different definition (MLS §7.3)", element.span,
                                   Note("the inherited definition", found.cls.cdef.span)))
    return problems


def _class_redeclaration_problems(element: ast.ClassDef, found) -> list[Diagnostic]:
    """MLS 7.3: `redeclare model M = X;` in a class body replaces an inherited replaceable, non-final
    class of the same visibility (the subtype rule is checked where the class is used)."""
    if found is None or found.cls is None or found.cls.cdef is None:
        return []  # not inherited from this base: `_collect` reports a redeclaration of nothing
    original = found.cls.cdef
    notes = (Note("the inherited definition", original.span),)
    if original.final:
        return [_error("EI002", f"`{element.name}` is final and cannot be redeclared (MLS 7.3)", element.span, *notes)]
    if not original.replaceable:
        return [_error("EI033", f"`{element.name}` is not replaceable, so it cannot be redeclared (declare it "
                       "`replaceable`, MLS 7.3)", element.span, *notes)]
    if original.protected != element.protected and element.redeclare:
        return [_error("EI033", f"`{element.name}` is {'protected' if original.protected else 'public'}: its "
                       "redeclaration must be too (MLS 7.3)", element.span, *notes)]
    return []


def _special_base(world: ClassWorld, base: ClassRef) -> str:
    """`a predefined type`, `an array class` or `a class with type prefixes` when `base` is one, else ''."""
    seen = 0
    while True:
        if base.is_builtin:
            return f"the predefined type `{base.name}`"
        body = base.cdef.body
        if not isinstance(body, ast.ShortClassBody) or seen > 50:
            return ""
        if body.dims:
            return f"the array class `{base.full_name}`"
        if body.prefix.flow or body.prefix.variability or body.prefix.causality:
            return f"the prefixed class `{base.full_name}`"
        found = world.resolve_class_ref(body.base, base.parent, quiet=True)
        if found is None:
            return ""
        base, seen = found, seen + 1


def _time_problems(cls: ClassRef) -> list[Diagnostic]:
    """MLS §3.6.7: `time` exists in models and blocks, not in records or connectors."""
    if cls.cdef.restriction not in ("connector", "record"):
        return []
    return [_error("EI028", f"`time` cannot be used in a {cls.cdef.restriction} (only in models and blocks; "
                   "MLS §3.6.7)", ref.span)
            for element in cls.elements() if isinstance(element, ast.Component)
            for ref in _time_refs(element.modification)]


def _time_refs(node) -> list[ast.ComponentRef]:
    """Every `time` reference below an AST node."""
    if isinstance(node, ast.ComponentRef):
        found = [node] if node.dotted == "time" and not node.is_global else []
        return found + [r for part in node.parts for sub in part.subscripts for r in _time_refs(sub)]
    if isinstance(node, tuple):
        return [r for item in node for r in _time_refs(item)]
    if is_dataclass(node):
        return [r for f in fields(node) if f.name != "span" for r in _time_refs(getattr(node, f.name))]
    return []


# ---------------------------------------------------------------- declarations


def declaration_problems(comp: ast.Component, owner: ClassRef, declared: ClassRef, base: ClassRef,
                         type_prefix: ast.TypePrefix, leaves) -> list[Diagnostic]:
    """The rules declaration `comp` (in class `owner`, of class `declared` that resolves to `base`) breaks.

    `leaves(cls)` gives (dotted name, TypePrefix) of every primitive variable of a structured
    class, prefixes merged along the way.
    """
    problems = []
    if (_is_partial(declared) or _is_partial(base)) and not comp.outer:  # an outer one is its inner
        problems.append(_error("EI025", f"`{comp.name}` is an instance of the partial class "
                               f"`{base.full_name}` (MLS §4.4.2)", comp.span))
    first = comp.type_name.parts[0].name
    if first == comp.name and not comp.type_name.is_global:
        problems.append(_error("EI024", f"the component `{comp.name}` has the name of its type, so the type "
                               "name would find the component (MLS §4.2)", comp.span))
    kind = declared.restriction if declared.restriction != "type" else base.restriction
    prefix = _merged(comp.prefix, type_prefix)
    problems += _prefix_kind_problems(comp, prefix, kind, base)
    if comp.prefix.stream:
        problems += _stream_problems(comp, owner, kind, base, leaves)
    if not base.is_builtin and kind in ("record", "connector", "class"):
        problems += _prefix_conflicts(comp, prefix, leaves(base))
    if owner.restriction == "block" and kind == "connector" and not comp.protected and not prefix.causality:
        acausal = [name for name, inner in leaves(base) if not inner.causality] if not base.is_builtin else [""]
        if acausal:
            problems.append(_error("EI021", f"a connector of a block must have only input or output variables "
                                   f"(MLS §4.6); `{comp.name}{'.' + acausal[0] if acausal[0] else ''}` has "
                                   "neither", comp.span))
    return problems


def _stream_problems(comp: ast.Component, owner: ClassRef, kind: str, base: ClassRef, leaves) -> list[Diagnostic]:
    """MLS 15.1: `stream` is declared in a connector, on a Real or a record of Reals."""
    if owner.restriction != "connector":
        return [_error("EI026", f"`stream` applies only in a connector (MLS 15.1); `{comp.name}` is declared in "
                       f"the {owner.restriction} `{owner.name}`", comp.span)]
    if base.is_builtin and base.name != "Real" or not base.is_builtin and kind not in ("record", "type"):
        what = base.name if base.is_builtin else f"a {kind}"
        return [_error("EI026", f"a stream variable is a Real or a record of Reals (MLS 15.1); `{comp.name}` is "
                       f"{what}", comp.span)]
    return []


def _is_partial(cls: ClassRef) -> bool:
    return cls.cdef is not None and cls.cdef.partial


def _merged(outer: ast.TypePrefix, inner: ast.TypePrefix) -> ast.TypePrefix:
    return ast.TypePrefix(outer.flow or inner.flow, outer.variability or inner.variability,
                          outer.causality or inner.causality, outer.stream or inner.stream)


def _prefix_kind_problems(comp: ast.Component, prefix: ast.TypePrefix, kind: str, base: ClassRef):
    words = [w for w in ("flow" if prefix.flow else None, prefix.variability, prefix.causality) if w]
    if words and kind not in PREFIXABLE:
        return [_error("EI026", f"`{words[0]}` applies only to components of a type, record or connector "
                       f"(MLS §4.4.2.2); `{comp.name}` is a {kind}", comp.span)]
    if prefix.flow and base.is_builtin and base.name != "Real":
        return [_error("EI026", f"a flow variable must be Real (MLS §4.4.2.2); `{comp.name}` is {base.name}",
                       comp.span)]
    if kind == "connector" and prefix.variability in ("parameter", "constant"):
        return [_error("EI027", f"the connector `{comp.name}` cannot be declared {prefix.variability} "
                       "(MLS §9.3)", comp.span)]
    return []


def _prefix_conflicts(comp: ast.Component, prefix: ast.TypePrefix, leaves) -> list[Diagnostic]:
    """MLS §4.4.2.2: `flow` or `input`/`output` on a structured component that has them inside."""
    for name, inner in leaves:
        if prefix.flow and inner.flow:
            word = "flow"
        elif prefix.causality and inner.causality:
            word = prefix.causality
        else:
            continue
        return [_error("EI026", f"`{word}` cannot be applied to `{comp.name}`: its element `{name}` already "
                       f"has `{inner.causality if word != 'flow' else 'flow'}` (MLS §4.4.2.2)", comp.span)]
    return []


def modification_problems(modification: ast.Modification) -> list[Diagnostic]:
    """MLS §7.2.4: two arguments of one modification may not give a value to the same element or attribute."""
    seen: dict[tuple[str, ...], ast.Node] = {}
    problems = []
    for path, node in _designations(modification.arguments, ()):
        if path in seen:
            problems.append(_error("EI029", f"`{'.'.join(path)}` is modified twice in one modification "
                                   "(MLS §7.2.4)", node.span, Note("first modified here", seen[path].span)))
        else:
            seen[path] = node
    return problems


def _designations(arguments, prefix: tuple[str, ...]):
    """(element path, argument) for each value an argument list gives, nested arguments included."""
    for argument in arguments:
        path = prefix + argument.name
        if isinstance(argument, ast.Redeclaration):  # it gives the whole element
            yield path, argument
            continue
        inner = argument.modification
        if inner is None:
            continue
        if inner.binding is not None:
            yield path, argument
        yield from _designations(inner.arguments, path)


# ---------------------------------------------------------------- connectors


def connector_problems(tree) -> list[Diagnostic]:
    """MLS §9.3.1: each connector class used balances its flow and potential variables (once per class)."""
    problems, seen = [], set()
    for node in tree.nodes.values():
        if not node.is_connector or node.is_array or node.cls.is_builtin or id(node.cls) in seen:
            continue
        parent = tree.nodes.get(node.parent) if node.parent is not None else None
        if parent is not None and parent.in_connector:
            continue  # counted with the connector it is part of
        seen.add(id(node.cls))
        problem = _balance(node, tree)
        if problem is not None:
            problems.append(problem)
    return problems


def _balance(node, tree) -> Diagnostic | None:
    cls = node.cls
    if cls.cdef is None or cls.cdef.partial or node.flow:
        return None
    flows = potentials = streams = 0
    residues: dict[str, int] = {}
    for leaf in node.leaves():
        if leaf.overdetermined:  # counted as its equalityConstraint's residues (MLS 9.3.1)
            if leaf.overdetermined not in residues:
                residues[leaf.overdetermined] = _residue_count(tree, leaf.overdetermined)
            continue
        if leaf.flow:
            flows += 1
        elif leaf.stream:
            streams += 1  # neither: the component gives its outflow value (MLS 15.1)
        elif leaf.causality is None and leaf.variability not in ("parameter", "constant"):
            potentials += 1
    if streams and flows != 1:
        return _error("EI021", f"the connector `{cls.full_name}` has stream variables and {flows} flow variables; "
                      "a stream connector has exactly one scalar flow variable (MLS 15.1)", cls.cdef.span,
                      Note(f"used by `{node.path}`", node.span))
    if any(count is None for count in residues.values()):
        return None  # the residue count is not known here: the compiler reports the function's problem
    potentials += sum(residues.values())
    if flows == 0 or flows == potentials:
        return None
    return _error("EF020", f"the connector `{cls.full_name}` has {flows} flow variable(s) but {potentials} "
                  "potential one(s); a connector must have as many of each, records and arrays expanded "
                  "(MLS §9.3.1)", cls.cdef.span, Note(f"used by `{node.path}`", node.span))


def _residue_count(tree, path: str) -> int | None:
    """The size of the `residue` output of the `equalityConstraint` of overdetermined instance `path`."""
    from .instantiate import StructuralError  # instantiate builds on this module

    builder = tree.builder
    found = builder.world.member(builder.equality_constraints[path], "equalityConstraint")
    if found is None or found.cls is None:
        return None
    outputs = [c for c, _o, _v in builder.class_info(found.cls).components if c.prefix.causality == "output"]
    if len(outputs) != 1:
        return None
    size = 1
    for dim in outputs[0].dims + outputs[0].type_dims:
        try:
            size *= int(builder.evaluate(dim, None, found.cls, {}, "the size of a residue"))
        except (StructuralError, CompileError):  # a size the function's own check reports
            return None
    return size
