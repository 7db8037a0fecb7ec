"""Flattening: an instantiated model becomes one flat scalar `FlatModel`.

`flatten(module_or_modules, model_name=None, libs=None)` looks the model up
(default: the only non-partial `model` of the files), instantiates it
(`compiler.instantiate`), then walks the instance tree in declaration order:

- every scalar variable becomes a `FlatVariable` (arrays scalarised, `x[1]`,
  `x[2,3]`), with kind, attributes, unit and description;
- a binding of a non-parameter is an equation (origin BINDING);
- equation sections are expanded: `for` unrolled, array equations element by
  element, `if` on parameters resolved, `if` on time-varying conditions kept
  as one Piecewise residual per equation (branches must have equal counts),
  `when` clauses collected as `FlatWhen`, `assert` as `FlatAssert`;
- `connect`s go to `compiler.connections` for the set equations;
- finally `compiler.balance` counts equations against unknowns.

Error codes of the front half of the compiler (names, instantiation, flattening):

| code  | meaning |
|-------|---------|
| EN001 | unknown name (with closest-name suggestions) |
| EN002 | unknown function, or a call of something that is not a function |
| EN003 | a class used as a value, or a package element that is not a constant |
| EN004 | a library file that does not define exactly the class its name promises (MLS §13.4) |
| EN005 | a library file whose `within` does not name the package of its folder (MLS §13.4) |
| EN006 | a protected element used from outside its class (MLS §4.1) |
| EN007 | a lookup the rules forbid: through a partial or non-package class, an import conflict or an import from a non-package (MLS §5.3.2, §13.2.1) |
| EI001 | `extends` cycle (the chain is shown), or a cycle of short classes |
| EI002 | modification of a `final` element |
| EI003 | a non-parameter where a value must be known while flattening (sizes, `for` ranges, `if` on parameters, subscripts) |
| EI004 | an array size that is not a non-negative integer |
| EI005 | an expression that cannot be evaluated while flattening |
| EI006 | a cycle among parameter bindings |
| EI007 | a parameter without a value where its value is needed |
| EI008 | a binding whose array shape does not match the declaration |
| EI009 | a modifier naming an element or attribute that does not exist |
| EI010 | a class containing itself, directly or through other components (the chain is shown) |
| EI011 | components nested deeper than the limit (`lang/limits.py`) |
| EI012 | an array, range or model with more elements than the limit |
| EI013 | a parameter or constant bound to an expression of `time` or of variables |
| EI014 | a function call whose inlined value is nested deeper or is larger than the limits (`lang/limits.py`) |
| EI020 | an element named `Real`, `Integer`, `Boolean` or `String` (MLS §4.8) |
| EI021 | a rule of connectors, records, packages or blocks broken (MLS §4.6) |
| EI022 | a base class of a kind the class may not extend (MLS §7.1.3) |
| EI023 | a predefined-type, array or prefixed base combined with other elements (MLS §4.5.2) |
| EI024 | a double declaration, or a component named as its type (MLS §4.2, §7.3) |
| EI025 | an instance of a partial class, or a partial model simulated (MLS §4.4.2) |
| EI026 | a type prefix not allowed on the component (MLS §4.4.2.2) |
| EI027 | a connector component declared `parameter` or `constant` (MLS §9.3) |
| EI028 | `time` used in a connector or record (MLS §3.6.7) |
| EI029 | one element modified twice in a modification (MLS §7.2.4) |
| EI032 | a conditional component read outside `connect`, or referred to while absent; a condition that is not a Boolean parameter (MLS §4.4.5) |
| EI033 | a redeclaration of an element that is not replaceable, is a constant, has no inherited original, or changes its visibility (MLS §7.3) |
| EI034 | a redeclared or constrained type that is no subtype of the constraining type (MLS §7.3.2) |
| EI031 | an `outer` component that is modified, or does not match its `inner` one (type, sizes; MLS §5.4) |
| EI030 | an enumeration literal written twice, or named like an attribute (`min`, `start`, ...; MLS §4.8.5) |
| EF001 | no model, several candidate models and no `-m`, or `-m` naming a package, function or type |
| EF002 | `connect` of connectors with different structure |
| EF003 | two sources (outputs) in one connection set |
| EF004 | an input of a component without a source |
| EF005 | `if`-equation on a time-varying condition with unequal branch sizes |
| EF006 | `connect` of something that is not a connector |
| EF007 | a construct not allowed where it is written (`connect` in a time-varying `if`, `reinit` outside `when`, ...) |
| EF008 | the two sides of an equation have different shapes |
| EF009 | the model is not balanced (equations against unknowns) |
| EF010 | a component breaking the local balance rule (reported with EF009) |
| EF011 | an experiment setting that cannot be simulated (StopTime before StartTime, Interval <= 0, too many output points) |
| EF012 | a constant without a value (MLS §3.8.1) |
| EF020 | a connector class with unequal numbers of flow and potential variables (MLS §9.3.1) |
| EF021 | a `connect` argument nested deeper than `m.c` (MLS §9.1) |
| EF022 | a causal, constant or parameter variable connected to one that is not (MLS §9.3) |
| EF023 | a constant bound to a parameter (MLS §3.8; bindings of `time` or of variables are EI013) |
| EF025 | an equation reading a member of an expandable connector that no connect makes present (MLS §9.1.3) |
| EF024 | overdetermined connectors (MLS §9.4): two `Connections.root` in one connected set, a loop of `Connections.branch` alone |
| EF101 | an expression that cannot be converted |
| EF102 | a subscript on a non-array, or the wrong number of subscripts |
| EF103 | an index out of range |
| EF104 | a connector or component used where a value is expected |
| EF105 | a wrong call of a user function |
| EF106 | array sizes that do not match (operands, constructor elements, an implicit `for` range) |
| EF107 | a construct a function may not contain (MLS 12.2): `der`, `when`, `time`, assigning an input, ... |
| EF108 | a condition (`if`, `while`, `assert`, `when`) that is not a Boolean scalar, or a `for` range that is no vector |
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import symengine as se

from ..lang import ast
from ..lang.memory import gc_paused
from ..lang.diagnostics import CompileError, Diagnostic, Note, printable
from ..lang.source import Span
from . import arrays, astutil, experiment, records, restrictions, symbolic
from . import symengine_api as api
from .connections import ConnectRecord, in_stream_symbol, paired_leaves, resolve_connections
from .overconstrained import ConnectionGraph, is_rooted, spanning_tree
from .flat import (
    FlatAssert, FlatDelay, FlatEquation, FlatModel, FlatVariable, FlatWhen, Origin, OriginKind, Sources, Variability,
)
from .algorithms import flatten_algorithm
from .funcbody import FunctionTable
from .functions import call_function, call_outputs
from .instantiate import (
    ATTRIBUTES, EMPTY, AbsentComponent, AlreadyReported, Instance, InstanceTree, StructuralError, instantiate,
)
from .lookup import ClassRef, ClassWorld, closest
from .records import RECORD_KINDS, pick_bound
from .symbolic import RecordValue
from .selection import choose_model


def flatten(module_or_modules, model_name: str | None = None, libs: list[str] | None = None,
            check_balance: bool = True, modifiers: dict[str, float] | None = None) -> FlatModel:
    """Flatten model `model_name` (dotted, e.g. `Circuits.RC`) of the given parsed file(s).

    `libs` are extra library roots (`--lib DIR`), searched before `MPHPATH`
    and the bundled library. With `check_balance`, an unbalanced model raises
    EF009/EF010. `modifiers` ({"N": 2000}) modify the model as `Model(N = 2000)`.
    Raises `CompileError` with all collected diagnostics.
    """
    modules = [module_or_modules] if isinstance(module_or_modules, ast.Module) else list(module_or_modules)
    with gc_paused():
        world = ClassWorld(modules, libs)
        cls = choose_model(modules, world, model_name)
        tree = instantiate(cls, world, raise_errors=False, modifiers=modifiers)
        tree.builder.errors += restrictions.connector_problems(tree)
        flat = Flattener(tree, world).run()
        flat = replace(flat, sources=Sources(dict(world.files), dict(world.top_files),
                                             tuple(str(r) for r in world.roots)))
        if check_balance:
            from .balance import check_balance as check

            check(flat, tree)
    return flat


class Scope:
    """Where an expression is converted: instance path, lexical class, `for` indices, and in an
    algorithm the values assigned so far (`env`: leaf Instance -> value, or None for its symbol)."""

    __slots__ = ("path", "lexical", "loop", "env")

    def __init__(self, path: str, lexical: ClassRef | None, loop: dict | None = None, env=None) -> None:
        self.path = path
        self.lexical = lexical
        self.loop = loop or {}
        self.env = env

    def with_index(self, name: str, value) -> "Scope":
        return Scope(self.path, self.lexical, {**self.loop, name: value}, self.env)

    def with_env(self, env) -> "Scope":
        return Scope(self.path, self.lexical, self.loop, env)


class Flattener:
    """Walks an InstanceTree and collects the flat model's parts."""

    def __init__(self, tree: InstanceTree, world: ClassWorld) -> None:
        self.tree = tree
        self.builder = tree.builder
        self.world = world
        self.variables: dict[str, FlatVariable] = {}
        self.equations: list[FlatEquation] = []
        self.initial: list[FlatEquation] = []
        self.whens: list[FlatWhen] = []
        self.asserts: list[FlatAssert] = []
        self.kept = FunctionTable()
        """User functions kept as code and their call signatures."""
        self.delays: list[FlatDelay] = []
        self.graph = ConnectionGraph()
        """`Connections.branch/root/potentialRoot` statements (MLS 9.4); connects are added at the end."""
        self.root_queries: dict[str, tuple[str, str]] = {}
        """Placeholder symbol name -> (`isRoot` or `rooted`, overdetermined path), decided at the end."""
        self.in_streams: dict[str, tuple[Instance, Span | None]] = {}
        self.buses: list[Instance] = []
        """The expandable connector instances (MLS 9.1.3), found before the equations are read."""
        self.expandable_pairs: list[tuple[Instance, Instance]] = []
        """connects between two expandable connectors (their members are united, MLS 9.1.3)."""
        """Stream variables whose `inStream` an equation reads -> (variable, the first use)."""
        self.connects: list[ConnectRecord] = []
        self.interfaces: list[tuple[Instance, str]] = []
        """(connector or input, path of the component where a connect to it would be written)."""
        self.errors: list[Diagnostic] = []
        self._error_keys: set = set()
        self._templates: dict[int, _Template | None] = {}
        """id(class) -> its equations as a template (None: the class cannot be templated)."""
        self._structural_use = False

    # ------------------------------------------------------------ driver

    def run(self) -> FlatModel:
        """The flat model, or a CompileError with every problem found."""
        root = self.tree.root
        self._augment_expandable()
        self._instance(root)
        self._remove_absent_members()
        broken = self._break_loops()
        result = resolve_connections(self.connects, self.interfaces, self._stream_flow, broken)
        self.errors += result.errors
        self.equations += result.equations
        self._define_in_streams(result)
        self.asserts += result.asserts
        self._check_inputs(result.unsourced_inputs)
        self._check_binding_variability()
        self._mark_when_targets()
        self._check_parameter_bindings()
        settings = self._experiment(root.cls)
        self.errors = self.builder.errors + self.errors
        if self.errors:
            raise CompileError(sorted(_unique(self.errors), key=_location))
        structural = {name: what for name, what in self.builder.evaluated.items() if name in self.variables}
        return FlatModel(
            name=root.cls.full_name, variables=self.variables, equations=tuple(self.equations),
            initial_equations=tuple(self.initial), whens=tuple(self.whens), asserts=tuple(self.asserts),
            functions=self.kept.functions, function_calls=self.kept.calls, delays=tuple(self.delays),
            experiment=settings,
            description=root.cls.cdef.description if root.cls.cdef else "", span=root.cls.cdef.span,
            structural=structural,
        )

    def error(self, code: str, message: str, span: Span | None, *notes: Note) -> None:
        self.errors.append(Diagnostic(code, message, span, tuple(notes)))

    def guarded(self, action) -> None:
        """Run `action`, turning its errors into collected diagnostics."""
        try:
            action()
        except StructuralError as err:
            self.errors.append(err.diagnostic)
        except symbolic.SymbolicError as err:
            self.error(err.code, err.message, err.span)
        except CompileError as err:
            self.errors += err.diagnostics
        except AlreadyReported:
            pass

    # ------------------------------------------------------------ instances

    def _instance(self, node: Instance) -> None:
        """Variables and equations of `node` and everything below it (declaration order)."""
        if node.is_array:
            for element in node.elements.values():
                self._instance(element)
            return
        if node.cls.is_builtin:
            self.guarded(lambda: self._variable(node))
            return
        self._check_modifiers(node)
        level = _component_of(node, self.tree) if node.path else ""
        for child in node.children.values():
            if child.parent != node.path:  # an `outer` component: the inner instance, flattened where it is
                continue
            if not node.in_connector and (child.is_connector or _plain_input(child)):
                self.interfaces.append((child, level))
            self._instance(child)
        self._sections(node)

    def _check_modifiers(self, node: Instance) -> None:
        """A modifier must name an existing component (EI009)."""
        declared = [c[0].name for c in self.tree.class_info(node.cls).components]
        for name, mod in node.mod.children.items():
            if name not in declared and mod.redeclare and isinstance(mod.redeclare[0].element, ast.ClassDef):
                found = self.tree.builder.world.member(node.cls, name)
                if found is not None and found.cls is not None:
                    continue  # `C c(redeclare model Load = R)`: used where `Load` is a type
            if name not in declared:
                suggestions = closest(name, declared)
                notes = [Note(f"did you mean {' or '.join(f'`{s}`' for s in suggestions)}?")] if suggestions else []
                self.error("EI009", f"`{node.cls.full_name}` has no component `{name}` to modify",
                           mod.span, *notes)

    def _sections(self, node: Instance) -> None:
        """The equations of `node`'s class; classes of plain `lhs = rhs` equations are converted once.

        The first instance of such a class is converted from the AST; its
        equations become a template whose symbols are renamed for every
        further instance (one symengine `xreplace`, no AST walk), which keeps
        big models of many equal components fast. A class whose conversion
        needed a subscript, a size or an array falls back to the AST walk.
        """
        info = self.tree.class_info(node.cls)
        self._equation_sections(node, info)
        for section, owner in info.algorithms:
            self.guarded(lambda s=section, o=owner: flatten_algorithm(self, s, Scope(node.path, o), o))

    def _equation_sections(self, node: Instance, info) -> None:
        template = self._templates.get(id(node.cls))
        if template is not None and node.path:
            equations, initial = template.instantiate(node.path)
            self.equations += equations
            self.initial += initial
            return
        marks = (len(self.equations), len(self.initial), len(self.errors), len(self.builder.errors))
        self._structural_use = False
        lookups = self.builder.instance_lookups
        for section, owner in info.equations:
            scope = Scope(node.path, owner)
            for equation in section.equations:
                self.guarded(lambda e=equation, s=scope, i=section.initial: self._equation(e, s, i))
        clean = marks[2:] == (len(self.errors), len(self.builder.errors)) and not self._structural_use \
            and lookups == self.builder.instance_lookups
        if node.path and clean and id(node.cls) not in self._templates and _plain_equations(info):
            self._templates[id(node.cls)] = _Template.build(
                node.path, self.equations[marks[0]:], self.initial[marks[1]:])

    # ------------------------------------------------------------ variables

    def _variable(self, leaf: Instance) -> None:
        mod = leaf.mod
        for name, child in mod.children.items():
            if name not in ATTRIBUTES:
                hint = closest(name, list(ATTRIBUTES))
                notes = [Note(f"did you mean `{hint[0]}`?")] if hint else []
                self.error("EI009", f"`{leaf.path}` of type {leaf.cls.name} has no attribute `{name}`",
                           child.span, *notes)
        attributes = {name: self._attribute(leaf, name) for name in ATTRIBUTES if name in mod.children}
        for name in ("start", "min", "max", "nominal"):
            if attributes.get(name) is not None:
                attributes[name] = self._enumeration_value(leaf, attributes[name], mod.children[name].binding)
        variability = _variability(leaf)
        binding = self._binding(leaf) if mod.binding is not None else None
        binding = self._enumeration_value(leaf, binding, mod.binding)
        if variability == Variability.CONSTANT and mod.binding is None and leaf.cls.name != "String":
            self.error("EF012", f"the constant `{leaf.path}` has no value: a constant is declared with "
                       "`= value` (MLS 3.8.1); for a value that may change between runs, declare a parameter",
                       leaf.span)
        is_fixed_kind = variability in (Variability.PARAMETER, Variability.CONSTANT)
        problem = _value_problem(binding, leaf.cls.name) if is_fixed_kind or isinstance(binding, RecordValue) \
            else None
        if problem:
            self.error("EF008", f"the binding of `{leaf.path}` {problem}", mod.binding.expr.span or leaf.span)
            binding = None
        if isinstance(binding, str) and not (is_fixed_kind and leaf.cls.name == "String"):
            self._string_binding(leaf, binding)
            binding = None
        decl = leaf.decl
        self.variables[leaf.path] = FlatVariable(
            name=leaf.path, type_name=leaf.cls.name, variability=variability, causality=leaf.causality,
            flow=leaf.flow, top_level=_top_level(leaf, self.tree), binding=binding if is_fixed_kind else None,
            start=attributes.get("start"), fixed=_bool(attributes.get("fixed")), min=attributes.get("min"),
            max=attributes.get("max"), nominal=attributes.get("nominal"), unit=attributes.get("unit") or "",
            display_unit=attributes.get("displayUnit") or "",
            state_select=attributes.get("stateSelect") or "default",
            description=decl.description if decl is not None else "",
            component=_component_of(leaf, self.tree), span=leaf.span,
        )
        if binding is not None and not is_fixed_kind:
            self._binding_equation(leaf, binding)

    def _enumeration_value(self, leaf: Instance, value, bound):
        """A binding of `leaf` as its number: an enumeration literal must be of the leaf's own
        enumeration type (MLS 4.8.5), and a variable of an enumeration type holds the ordinal."""
        values = list(value.flat) if isinstance(value, np.ndarray) else [value]
        literals = [v for v in values if isinstance(v, symbolic.EnumLiteral)]
        if leaf.enumeration and any(isinstance(v, se.Basic) and v.is_Number for v in values):
            self.error("EF008", f"`{leaf.path}` is of type `{leaf.enumeration}`, but it is bound to a number; "
                       "use a literal of the enumeration (MLS 4.8.5)", bound.expr.span or leaf.span)
            return None
        if not literals:
            return value
        wrong = next((v for v in literals if v.type_name != leaf.enumeration), None)
        if wrong is not None:
            kind = f"of type `{leaf.enumeration}`" if leaf.enumeration else f"{_article(leaf.cls.name)} {leaf.cls.name}"
            self.error("EF008", f"`{leaf.path}` is {kind}, but it is bound to the enumeration literal `{wrong!r}`"
                       + ("" if leaf.enumeration else f"; use `Integer({wrong!r})` for its ordinal"),
                       bound.expr.span or leaf.span)
            return None
        return symbolic.as_number(value)

    def _string_binding(self, leaf: Instance, text: str) -> None:
        """EF101: a string bound to a number, or to a String variable that is not a parameter
        (only String parameters and constants have a use: descriptions, file names)."""
        shown = printable(text if len(text) <= 40 else text[:37] + "...")
        span = leaf.mod.binding.expr.span or leaf.span
        if (span, "string") in self._error_keys:
            return  # one message per declaration, not per element of an array
        self._error_keys.add((span, "string"))
        name = leaf.path.rsplit("[", 1)[0] if leaf.path.endswith("]") else leaf.path
        if leaf.cls.name != "String":
            self.error("EF101", f"`{name}` is {_article(leaf.cls.name)} {leaf.cls.name}, but it is bound to "
                       f"the string \"{shown}\"", span)
        else:
            self.error("EF101", f"the String `{leaf.path}` must be a parameter or a constant to have a value",
                       leaf.span)

    def _state_select(self, expr: ast.Expr, bound, leaf: Instance) -> str:
        """`StateSelect.prefer`, or an `if` over parameters choosing one (the MSL media's
        `if preferredMediumStates then StateSelect.prefer else StateSelect.default`)."""
        while isinstance(expr, ast.IfExpr):
            chosen = expr.else_value
            for condition, value in expr.branches:
                known = self.tree.evaluate(condition, bound.scope, bound.lexical, None,
                                           f"the stateSelect of `{leaf.path}`")
                if symbolic.as_condition(known, condition.span) == se.true:
                    chosen = value
                    break
            expr = chosen
        if isinstance(expr, ast.ComponentRef) and expr.parts[-1].name in ("never", "avoid", "default", "prefer",
                                                                            "always"):
            return expr.parts[-1].name
        raise StructuralError("EI005", "stateSelect must be StateSelect.never|avoid|default|prefer|always", expr.span)

    def _attribute(self, leaf: Instance, name: str):
        bound = leaf.mod.children[name].binding
        if bound is None:
            return None
        if name == "stateSelect":
            return self._state_select(bound.expr, bound, leaf)
        if name == "fixed":
            value = self.builder.bound_value(bound, f"the `fixed` attribute of `{leaf.path}`")
            return bool(symbolic.as_condition(value) == se.true)
        value = self._convert_bound(bound)
        if name in ("unit", "displayUnit", "quantity"):
            return value if isinstance(value, str) else str(value)
        problem = _value_problem(value, leaf.cls.name)
        if problem:
            self.error("EF008", f"the `{name}` of `{leaf.path}` {problem}", bound.expr.span or leaf.span)
            return None
        return value

    def _binding(self, leaf: Instance):
        return self._convert_bound(leaf.mod.binding)

    def _convert_bound(self, bound):
        """The value of a modifier or binding in the scope it was written in (a literal directly)."""
        expr = bound.expr
        if isinstance(expr, ast.Number) and not bound.fields:  # `each m = 1` on 10,000 masses: no resolver
            return symbolic.number(expr.value) if expr.is_integer else se.Float(float(expr.value))
        if isinstance(expr, ast.String) and not bound.fields:
            return expr.value
        value = self.convert(expr, Scope(bound.scope, bound.lexical))
        return pick_bound(value, bound, expr.span)

    def _binding_equation(self, leaf: Instance, value) -> None:
        if isinstance(value, np.ndarray):
            self.error("EF008", f"binding of scalar `{leaf.path}` is an array", leaf.span)
            return
        symbol = symbolic.var(leaf.path)
        value = symbolic.as_number(value)
        origin = Origin(OriginKind.BINDING, _component_of(leaf, self.tree))
        self.equations.append(FlatEquation(symbol - value, origin, leaf.span, f"{symbol} = {value}",
                                           lhs=symbol, rhs=value))

    # ------------------------------------------------------------ expressions

    def convert(self, expr: ast.Expr, scope: Scope):
        """Symbolic value of `expr`: variables as symbols, package constants and loop indices as numbers."""
        def index_value(sub, end):
            self._structural_use = True
            return self.builder._index(sub, scope.path, scope.lexical, scope.loop, end)

        def resolve(ref: ast.ComponentRef):
            target = self.builder.locate(ref, scope.path, scope.lexical, scope.loop, index_value)
            return self._value(target, ref, scope.env)

        def call(node: ast.Call, args, named):
            if not node.func.is_global and node.func.dotted == "delay":
                return self._delay(node, args)
            if not node.func.is_global and node.func.dotted in ("inStream", "actualStream"):
                return self._stream_operator(node, args)
            if _graph_operator(node) in ("isRoot", "rooted"):
                return self._root_query(node, scope)
            return call_function(self.builder, node, args, named, scope.lexical, kept=self.kept, scope=scope.path)

        def structural(node):
            self._structural_use = True
            return self.tree.evaluate(node, scope.path, scope.lexical, scope.loop, "this size")

        return symbolic.to_symbolic(expr, resolve, call=call, is_constant=self._is_constant, structural=structural)

    def _value(self, target, ref: ast.ComponentRef, env=None):
        if isinstance(target, Instance):
            if target.is_array:
                self._structural_use = True
                out = np.empty(target.dims, dtype=object)
                for index, element in target.elements.items():
                    out[tuple(i - 1 for i in index)] = self._value(element, ref, env)
                return out
            if target.kind in RECORD_KINDS:
                components = [comp for comp, _owner, _via in self.builder.class_info(target.cls).components]
                return RecordValue(target.cls.full_name, {
                    comp.name: self._value(self.builder.child(target, comp.name), ref, env) for comp in components},
                    frozenset(comp.name for comp in components if comp.prefix.variability == "constant"))
            if not target.cls.is_builtin:
                raise StructuralError("EF104", f"`{target.path}` is a {target.kind}, not a value", ref.span)
            if target.cls.name == "String":  # known while flattening (SPEC 1.2: parameters only)
                return self.builder.leaf_value(target, ref, "a String")
            assigned = env(target) if env is not None else None
            return symbolic.var(target.path) if assigned is None else assigned
        if isinstance(target, np.ndarray):
            return symbolic._elementwise(lambda t: self._value(t, ref, env), target)
        if isinstance(target, (int, float)):
            return symbolic.number(target)
        if isinstance(target, se.Basic):
            return target
        return self.builder.value_of_target(target, ref, "a constant")

    def _delay(self, node: ast.Call, args: list):
        """`delay(e, d[, dmax])`: the application `delay(k, d, time)` of the k-th delayed expression (MLS 3.7.4.1)."""
        if len(args) not in (2, 3) or any(isinstance(a, (np.ndarray, str)) for a in args):
            raise StructuralError("EF105", "`delay` takes a scalar expression, a delay and optionally the "
                                  "largest delay: delay(e, d) or delay(e, d, dmax)", node.span)
        expression, delay = symbolic.as_number(args[0]), symbolic.as_number(args[1])
        largest = symbolic.as_number(args[2]) if len(args) == 3 else delay
        if not all(self._is_constant(s) for s in largest.free_symbols):
            raise StructuralError("EF105", "the largest delay of `delay(e, d, dmax)` must be a parameter "
                                  "expression (give dmax for a varying delay)", node.span)
        self.delays.append(FlatDelay(expression, delay, largest, node.span))
        self._structural_use = True  # each instance has delays of its own: no equation template
        # `time` as an argument: the value varies with time, though no unknown of now enters it
        return symbolic.function("delay")(se.Integer(len(self.delays) - 1), delay, symbolic.TIME)

    def _stream_operator(self, node: ast.Call, args: list):
        """`inStream(c.h)`: a variable defined by c's connection set; `actualStream(c.h)` = if the flow
        into the component is positive, `inStream(c.h)`, else c.h (MLS 15.2, 15.3)."""
        name = node.func.dotted
        leaf = self.tree.nodes.get(args[0].name) if len(args) == 1 and symbolic.api.is_symbol(args[0]) else None
        if leaf is None or not leaf.stream:
            raise StructuralError("EF105", f"`{name}` takes a stream variable of a connector, `{name}(c.h)` "
                                  "(MLS 15.2)", node.span)
        self.in_streams.setdefault(leaf.path, (leaf, node.span))
        self._structural_use = True  # the symbol names its variable: no equation template to rename
        value = in_stream_symbol(leaf.path)
        if name == "inStream":
            return value
        flow = symbolic.var(self._stream_flow(leaf).path)
        return se.Piecewise((value, symbolic._no_event(se.Lt(0, flow))), (args[0], True))

    def _stream_flow(self, leaf: Instance) -> Instance:
        """The flow variable of the connector holding stream variable `leaf` (MLS 15.1: exactly one)."""
        connector = leaf
        while connector.parent is not None and self.tree.nodes[connector.parent].in_connector:
            connector = self.tree.nodes[connector.parent]
        flows = [f for f in connector.leaves() if f.flow]
        if len(flows) != 1:
            raise CompileError([Diagnostic("EI021", f"`{connector.path}` has stream variables and {len(flows)} "
                                           "flow variables; a stream connector has exactly one scalar flow "
                                           "variable (MLS 15.1)", connector.span)])
        return flows[0]

    def _define_in_streams(self, result) -> None:
        """A variable `inStream(p)` and its equation for every one an equation reads, and for those
        their definitions read in turn (an outside connector's comes from the level above)."""
        if not self.in_streams and not result.streams:
            return
        pending = list(self.in_streams) + [p for eq in result.equations for p in _in_stream_paths(eq.residual)]
        defined: set[str] = set()
        while pending:
            path = pending.pop()
            if path in defined:
                continue
            defined.add(path)
            leaf = self.tree.nodes[path]
            value = result.in_stream.get(path, symbolic.var(path))  # alone in its set: itself
            symbol = in_stream_symbol(path)
            component = _component_of(leaf, self.tree)
            self.variables[symbol.name] = FlatVariable(name=symbol.name, description=f"inStream({path})",
                                                       component=component, span=leaf.span)
            self.equations.append(FlatEquation(symbol - value, Origin(OriginKind.CONNECTION, component, str(symbol)),
                                               leaf.span, f"{symbol} = {value}", lhs=symbol, rhs=value))
            pending += _in_stream_paths(value)

    def _is_constant(self, symbol) -> bool:
        node = self.tree.nodes.get(symbol.name)
        return node is not None and node.variability in ("parameter", "constant")

    # ------------------------------------------------------------ equations

    def _equation(self, eq, scope: Scope, initial: bool, sink: list | None = None) -> None:
        """Expand one equation into `sink` (default: the model's equations or initial equations)."""
        target = sink if sink is not None else (self.initial if initial else self.equations)
        kind = OriginKind.INITIAL if initial else OriginKind.COMPONENT
        if isinstance(eq, ast.SimpleEquation):
            self._simple(eq, scope, target, kind)
        elif isinstance(eq, ast.ForEquation):
            self._for(eq, scope, lambda e, s: self._equation(e, s, initial, sink))
        elif isinstance(eq, ast.IfEquation):
            self._if(eq, scope, initial, target, kind, sink)
        elif isinstance(eq, ast.ConnectEquation):
            if sink is not None or initial:
                self.error("EF007", "`connect` is not allowed here (time-varying `if` or initial equation)", eq.span)
                return
            self._connect(eq, scope)
        elif isinstance(eq, ast.WhenEquation):
            if sink is not None or initial:
                self.error("EF007", "`when` is not allowed inside an `if` on a time-varying condition "
                           "or in an initial equation", eq.span)
                return
            self._when(eq, scope)
        elif isinstance(eq, ast.CallEquation) and _graph_operator(eq.call) is not None:
            if sink is not None or initial:
                self.error("EF007", f"`{eq.call.func.dotted}` is not allowed inside an `if` on a time-varying "
                           "condition or in an initial equation (MLS 9.4)", eq.span)
                return
            self._graph_statement(eq, scope)
        elif isinstance(eq, ast.CallEquation):
            self._call_equation(eq, scope)

    # ------------------------------------------------------------ overdetermined connectors (MLS 9.4)

    def _graph_statement(self, eq: ast.CallEquation, scope: Scope) -> None:
        """`Connections.branch(a, b)`, `root(a)`, `potentialRoot(a[, priority])`: recorded for the graph."""
        name, call = _graph_operator(eq.call), eq.call
        arity = {"branch": (2, 2), "root": (1, 1), "potentialRoot": (1, 2), "uniqueRoot": (1, 2)}.get(name)
        if arity is None or not arity[0] <= len(call.args) + len(call.named_args) <= arity[1]:
            raise StructuralError("EF105", f"`Connections.{name}` is not a statement taking these arguments "
                                  "(MLS 9.4: branch(a, b), root(a), potentialRoot(a, priority))", eq.span)
        nodes = [self._overdetermined_node(arg, scope) for arg in call.args[:arity[0]]]
        if name == "branch":
            self.graph.branches.append((nodes[0], nodes[1], eq.span))
        elif name == "root":
            self.graph.roots.append((nodes[0], eq.span))
        elif name == "potentialRoot":
            priority_node = call.args[1] if len(call.args) > 1 else \
                next((a.value for a in call.named_args if a.name == "priority"), None)
            priority = 0 if priority_node is None else self.tree.evaluate(priority_node, scope.path, scope.lexical,
                                                                           scope.loop, "the priority of a root")
            self.graph.potential_roots.append((nodes[0], int(priority), eq.span))
        else:
            raise StructuralError("EP014", f"`Connections.{name}` is not supported by mphlang (Modelica feature "
                                  "outside the .mph subset)", eq.span)

    def _locate_connected(self, ref: ast.ComponentRef, scope: Scope):
        """What `ref` names as an argument of `connect` or of a `Connections` operator (conditional
        components allowed, subscripts evaluated)."""
        def index_value(sub, end):
            return self.builder._index(sub, scope.path, scope.lexical, scope.loop, end)
        return self.builder.locate(ref, scope.path, scope.lexical, scope.loop, index_value, connect=True)

    def _overdetermined_node(self, ref, scope: Scope) -> str:
        """The path of the overdetermined instance (type or record with `equalityConstraint`) `ref` names."""
        target = self._locate_connected(ref, scope) if isinstance(ref, ast.ComponentRef) else None
        if not isinstance(target, Instance) or target.overdetermined != target.path:
            shown = ref.dotted if isinstance(ref, ast.ComponentRef) else "this argument"
            raise StructuralError("EF105", f"`{shown}` is not an overdetermined type or record (one with an "
                                  "`equalityConstraint` function, MLS 9.4)", getattr(ref, "span", None))
        return target.path

    def _root_query(self, node: ast.Call, scope: Scope):
        """`Connections.isRoot(a)` / `rooted(a)`: a placeholder, true or false once the graph is known."""
        name = _graph_operator(node)
        if len(node.args) != 1:
            raise StructuralError("EF105", f"`Connections.{name}` takes one argument (MLS 9.4)", node.span)
        path = self._overdetermined_node(node.args[0], scope)
        symbol = symbolic.var(f"Connections.{name}({path})")
        self.root_queries[symbol.name] = (name, path)
        self._structural_use = True
        return se.Eq(symbol, 1)

    def _break_loops(self) -> set:
        """The spanning tree of the overdetermined connections: the (record, node a, node b) pairs of the
        connects it breaks, whose `equalityConstraint` residues are added here (MLS 9.4.2)."""
        if not self.builder.equality_constraints:
            return set()  # no overdetermined instance: no graph (the usual model)
        for index, record in enumerate(self.connects):
            pairs = {(a.overdetermined, b.overdetermined) for a, b in paired_leaves(record)
                     if a.overdetermined and b.overdetermined}
            self.graph.connects += [(a, b, index) for a, b in sorted(pairs)]
        if self.graph.empty:
            return set()
        tree = spanning_tree(self.graph)
        self.errors += tree.errors
        for a, b, index in sorted(tree.broken, key=lambda e: e[2]):
            self.guarded(lambda a=a, b=b, r=self.connects[index]: self._equality_constraint(a, b, r))
        decided = {name: (node in tree.roots if kind == "isRoot" else is_rooted(tree, self.graph, node))
                   for name, (kind, node) in self.root_queries.items()}
        if decided:
            self._decide_root_queries(decided)
        return {(id(self.connects[index]), a, b) for a, b, index in tree.broken}

    def _equality_constraint(self, a: str, b: str, record: ConnectRecord) -> None:
        """`0 = equalityConstraint(a, b)`: the residues that replace equating a broken connect's nodes."""
        cls = self.builder.equality_constraints[a]
        ref = ast.ComponentRef((ast.RefPart("equalityConstraint"),), span=record.span)
        call = ast.Call(ref, (), span=record.span)
        values = [self._value(self.tree.nodes[p], ref) for p in (a, b)]
        residues = call_function(self.builder, call, values, {}, cls, kept=self.kept)
        origin = Origin(OriginKind.CONNECTION, record.component, f"equalityConstraint({a}, {b}) of {record.text}")
        for residue in np.asarray(residues, dtype=object).flat:
            value = symbolic.as_number(residue)
            self.equations.append(FlatEquation(value, origin, record.span, f"0 = {value}"))

    def _decide_root_queries(self, decided: dict[str, bool]) -> None:
        mapping = {symbolic.var(name): se.Integer(1 if value else 0) for name, value in decided.items()}

        def decided_in(equation: FlatEquation) -> FlatEquation:
            if not any(s in mapping for s in equation.residual.free_symbols):
                return equation
            sides = {k: getattr(equation, k).xreplace(mapping) for k in ("lhs", "rhs") if getattr(equation, k) is not None}
            return replace(equation, residual=equation.residual.xreplace(mapping), **sides)

        self.equations = [decided_in(e) for e in self.equations]
        self.initial = [decided_in(e) for e in self.initial]
        self.asserts = [replace(a, condition=a.condition.xreplace(mapping)) for a in self.asserts]

    def _simple(self, eq: ast.SimpleEquation, scope: Scope, target: list, kind: OriginKind) -> None:
        if isinstance(eq.lhs, ast.OutputTuple):
            self._multi_output(eq, scope, target, kind)
            return
        lhs, rhs = self.convert(eq.lhs, scope), self.convert(eq.rhs, scope)
        origin = Origin(kind, scope.path)
        for left, right in _pairs(lhs, rhs, eq.span):
            left, right = symbolic.as_number(left), symbolic.as_number(right)
            target.append(FlatEquation(left - right, origin, eq.span, f"{left} = {right}", lhs=left, rhs=right))

    def _multi_output(self, eq: ast.SimpleEquation, scope: Scope, target: list, kind: OriginKind) -> None:
        """`(a, , c) = f(x)`: each listed output of the call equals its slot (MLS 8.3.1)."""
        outputs = self.call_outputs(eq.rhs, scope, len(eq.lhs.elements), eq.span)
        origin = Origin(kind, scope.path)
        for slot, value in zip(eq.lhs.elements, outputs):
            if slot is None:
                continue
            for left, right in _pairs(self.convert(slot, scope), value, eq.span):
                left, right = symbolic.as_number(left), symbolic.as_number(right)
                target.append(FlatEquation(left - right, origin, eq.span, f"{left} = {right}", lhs=left, rhs=right))

    def call_outputs(self, node, scope: Scope, wanted: int, span) -> list:
        """The first `wanted` outputs of user-function call `node` (the right side of `(a, b) = f(x)`)."""
        if not isinstance(node, ast.Call) or (not node.func.is_global and node.func.dotted in symbolic.BUILTIN_NAMES):
            raise StructuralError("EF105", "the right side of `(a, b) = ...` must be a call of a user function "
                                  "with several outputs", span)
        args = [self.convert(a, scope) for a in node.args]
        named = {n.name: self.convert(n.value, scope) for n in node.named_args}
        return call_outputs(self.builder, node, args, named, scope.lexical, kept=self.kept, wanted=wanted,
                            scope=scope.path)

    def _for(self, eq, scope: Scope, body_action) -> None:
        """Unroll a `for` (several indices nest, the first outermost)."""
        def unroll(indices, current: Scope):
            if not indices:
                for inner in eq.body:
                    self.guarded(lambda e=inner, s=current: body_action(e, s))
                return
            index = indices[0]
            if index.range is None:
                values = self._implicit_range(index, eq.body, current)
            else:
                values = self.tree.evaluate(index.range, current.path, current.lexical, current.loop,
                                            f"the range of `for {index.name}`")
            if not isinstance(values, np.ndarray):
                raise StructuralError("EF108", f"the range of `for {index.name}` must be a vector, not a scalar",
                                      index.range.span)
            for value in values.flat:
                unroll(indices[1:], current.with_index(index.name, value))

        unroll(list(eq.indices), scope)

    def _implicit_range(self, index: ast.ForIndex, body, scope: Scope) -> np.ndarray:
        """`for i loop` ranges over the dimension `i` subscripts in the body (MLS 11.2.2.2); every
        such dimension must have the same size."""
        sizes = {}
        for ref, dimension in astutil.index_uses(body, index.name):
            try:
                value = self.convert(ref, scope)
            except (StructuralError, symbolic.SymbolicError):
                continue  # it needs other iterators: the other uses decide
            if isinstance(value, np.ndarray) and value.ndim > dimension:
                sizes.setdefault(value.shape[dimension], ref)
        if not sizes:
            raise StructuralError("EF007", f"`for {index.name}` has no range and `{index.name}` indexes no array "
                                  "to take one from", index.span)
        if len(sizes) > 1:
            listing = ", ".join(f"`{ref.dotted}` ({size})" for size, ref in sizes.items())
            raise StructuralError("EF106", f"the implicit range of `for {index.name}` is ambiguous: it indexes "
                                  f"dimensions of different sizes: {listing}", index.span)
        self._structural_use = True
        return symbolic.range_values(1, 1, next(iter(sizes)), index.span)

    def _static_condition(self, condition: ast.Expr, scope: Scope):
        """se.true/se.false when the condition is known while flattening, else None."""
        try:
            value = self.tree.evaluate(condition, scope.path, scope.lexical, scope.loop, "this condition")
        except StructuralError as err:
            if err.diagnostic.code in ("EI003", "EI007"):
                return None
            raise
        value = symbolic.as_condition(value, condition.span)
        return value if api.is_boolean_atom(value) else None

    def _if(self, eq: ast.IfEquation, scope: Scope, initial: bool, target: list, kind, sink) -> None:
        branches = []
        for condition, body in eq.branches:
            self.check_condition(condition, scope, "if")
            known = self._static_condition(condition, scope)
            if known == se.false:
                continue
            if known == se.true and not branches:
                for inner in body:
                    self.guarded(lambda e=inner: self._equation(e, scope, initial, sink))
                return
            branches.append((condition if known is None else None, body))
            if known == se.true:
                break
        else:
            branches.append((None, eq.else_body))
        if len(branches) == 1:
            for inner in branches[0][1]:
                self.guarded(lambda e=inner: self._equation(e, scope, initial, sink))
            return
        self._dynamic_if(eq, branches, scope, initial, target, kind)

    def _dynamic_if(self, eq, branches, scope: Scope, initial: bool, target: list, kind) -> None:
        """One Piecewise residual per equation position; every branch must have as many (EF005)."""
        collected = []
        for condition, body in branches:
            equations: list[FlatEquation] = []
            for inner in body:
                self._equation(inner, scope, initial, equations)
            cond = se.true if condition is None else symbolic.as_condition(self.convert(condition, scope),
                                                                           condition.span)
            collected.append((cond, equations))
        counts = [len(eqs) for _, eqs in collected]
        if len(set(counts)) > 1:
            self.error("EF005", "the branches of an `if` on a time-varying condition must have the same number "
                       f"of equations, they have {', '.join(map(str, counts))}", eq.span)
            return
        origin = Origin(kind, scope.path)
        for position in range(counts[0]):
            pieces = [(eqs[position].residual, cond) for cond, eqs in collected]
            text = _if_text([(cond, eqs[position].equation_text()) for cond, eqs in collected])
            target.append(FlatEquation(se.Piecewise(*pieces), origin, eq.span, text))

    # ------------------------------------------------------------ connect, when, calls

    # ------------------------------------------------------------ expandable connectors (MLS 9.1.3)

    def _augment_expandable(self) -> None:
        """Members that connects add to expandable connectors, before any equation reads them: a
        `connect(m.ro, ec.ro)` with `ro` undeclared makes `ec.ro` of the type of `m.ro`, and the
        expandable connectors connected to each other get the union of their members."""
        self.buses = [n for n in self.tree.nodes.values() if _is_expandable(n)]
        if not self.buses:
            return
        for bus in self.buses:
            for name, mod in bus.mod.children.items():
                self.error("EF002", f"`{bus.path}.{name}` is a member of an expandable connector, which cannot be "
                           "modified: it takes what is connected to it (MLS 9.1.3)", mod.span or bus.span)
        for node in list(self.tree.nodes.values()):
            if node.cls.is_builtin or node.is_array or node.in_connector:
                continue
            for section, owner in self.tree.class_info(node.cls).equations:
                scope = Scope(node.path, owner)
                for eq in section.equations:
                    if isinstance(eq, ast.ConnectEquation) and not section.initial:
                        self.guarded(lambda e=eq, s=scope: self._augment(e, s))
        self._unite_expandable()

    def _augment(self, eq: ast.ConnectEquation, scope: Scope) -> None:
        sides = [self._bus_side(ref, scope) for ref in (eq.a, eq.b)]
        missing = [s for s in sides if isinstance(s, tuple)]
        if len(missing) == 2:
            raise StructuralError("EF002", "a connect between two undeclared members of expandable connectors: "
                                  "one side must give the member its type (MLS 9.1.3)", eq.span)
        if missing:
            (bus, name), other = missing[0], next(s for s in sides if not isinstance(s, tuple))
            if isinstance(other, Instance):
                self._add_member(bus, name, other)
        elif all(isinstance(s, Instance) and _is_expandable(s) for s in sides):
            self.expandable_pairs.append((sides[0], sides[1]))

    def _bus_side(self, ref: ast.ComponentRef, scope: Scope):
        """The instance `ref` names, or (expandable connector, member name) for a member not there yet."""
        if len(ref.parts) > 1 and not ref.parts[-1].subscripts:
            prefix = ast.ComponentRef(ref.parts[:-1], ref.is_global, span=ref.span)
            try:
                bus = self._locate_connected(prefix, scope)
            except (StructuralError, CompileError):
                bus = None
            name = ref.parts[-1].name
            if isinstance(bus, Instance) and _is_expandable(bus) and self.builder.child(bus, name) is None:
                return bus, name
        try:
            return self._locate_connected(ref, scope)
        except (StructuralError, CompileError):
            return None  # the main pass reports it

    def _add_member(self, bus: Instance, name: str, template: Instance) -> None:
        if name not in bus.children:
            bus.children[name] = self._clone(template, f"{bus.path}.{name}", bus.path)

    def _clone(self, template: Instance, path: str, parent: str) -> Instance:
        """A member made after `template`'s structure (its variables, none of its modifications)."""
        copy = replace(template, path=path, parent=parent, mod=EMPTY, children={}, elements={}, in_connector=True,
                       in_expandable=True, causality=None)  # a bus member has no causality of its own
        self.tree.nodes[path] = copy
        for name, child in template.children.items():
            if child.parent == template.path:
                copy.children[name] = self._clone(child, f"{path}.{name}", path)
        for index, element in template.elements.items():
            copy.elements[index] = self._clone(element, f"{path}[{','.join(map(str, index))}]", parent)
        return copy

    def _unite_expandable(self) -> None:
        """Every expandable connector of a connected group has every member any of them has."""
        groups: dict[str, list[Instance]] = {}
        root = {}

        def find(path):
            while root.get(path, path) != path:
                path = root[path]
            return path

        for a, b in self.expandable_pairs:
            root.setdefault(a.path, a.path)
            root.setdefault(b.path, b.path)
            root[find(b.path)] = find(a.path)
        for a, b in self.expandable_pairs:
            for bus in (a, b):
                members = groups.setdefault(find(bus.path), [])
                if bus not in members:
                    members.append(bus)
        for members in groups.values():
            union = {}
            for bus in members:
                for name, child in bus.children.items():
                    union.setdefault(name, child)
            for bus in members:
                for name, template in union.items():
                    self._add_member(bus, name, template)

    def _remove_absent_members(self) -> None:
        """A member of an expandable connector that no connect reaches is not present (MLS 9.1.3):
        its variables are removed, and an equation that reads one is an error."""
        if not self.buses:
            return
        connected = {leaf.path for record in self.connects for side in (record.a, record.b) for leaf in side.leaves()}
        absent = set()
        for bus in self.buses:
            for member in bus.children.values():
                leaves = [leaf.path for leaf in member.leaves()]
                if leaves and not any(p in connected for p in leaves):
                    absent.update(leaves)
        if not absent:
            return
        readers = [(e.residual, e.span) for e in self.equations + self.initial]
        for expr, span in readers + [(a.condition, a.span) for a in self.asserts]:
            used = sorted(s.name for s in expr.free_symbols if s.name in absent)
            if used:
                self.error("EF025", f"`{used[0]}` is a member of an expandable connector that no connect makes "
                           "present, so nothing can read it (MLS 9.1.3)", span)
        for path in absent:
            self.variables.pop(path, None)
        self.interfaces = [(c, level) for c, level in self.interfaces if not any(l.path in absent for l in c.leaves())]

    def _expandable_connect(self, eq: ast.ConnectEquation, scope: Scope, a: Instance, b: Instance) -> None:
        """connect(ec1, ec2): each member of one connected to the member of that name of the other."""
        for name in a.children:
            if name not in b.children:
                continue
            refs = [ast.ComponentRef(ref.parts + (ast.RefPart(name),), ref.is_global, span=ref.span)
                    for ref in (eq.a, eq.b)]
            sides = [self._connectors(side.children[name], r, scope) for side, r in ((a, refs[0]), (b, refs[1]))]
            for (x, x_inside), (y, y_inside) in zip(*sides):
                text = f"connect({_strip(x.path, scope.path)}, {_strip(y.path, scope.path)})"
                self.connects.append(ConnectRecord(x, y, x_inside, y_inside, scope.path, text, eq.span))

    def _connect(self, eq: ast.ConnectEquation, scope: Scope) -> None:
        sides = []
        for ref in (eq.a, eq.b):
            try:
                target = self._locate_connected(ref, scope)
            except AbsentComponent:
                return  # a connect to a conditional component that is absent is removed (MLS 4.4.5)
            if isinstance(target, Instance) and _is_expandable(target):
                sides.append(target)
                continue
            sides.append(self._connectors(target, ref, scope))
        if any(isinstance(side, Instance) for side in sides):
            if not all(isinstance(side, Instance) for side in sides):
                raise StructuralError("EF002", "an expandable connector can be connected only to another "
                                      "expandable connector or through its members (MLS 9.1.3)", eq.span)
            self._expandable_connect(eq, scope, sides[0], sides[1])
            return
        a_list, b_list = sides
        if len(a_list) != len(b_list):
            self.error("EF002", f"cannot connect {len(a_list)} connectors to {len(b_list)}", eq.span)
            return
        for (a, a_inside), (b, b_inside) in zip(a_list, b_list):
            text = f"connect({_strip(a.path, scope.path)}, {_strip(b.path, scope.path)})"
            self.connects.append(ConnectRecord(a, b, a_inside, b_inside, scope.path, text, eq.span))

    def _connectors(self, target, ref: ast.ComponentRef, scope: Scope) -> list[tuple[Instance, bool]]:
        """The connector instances a connect side names, each with its inside flag."""
        items = list(target.flat) if isinstance(target, np.ndarray) else [target]
        expanded = []
        for item in items:
            if isinstance(item, Instance) and item.is_array:
                expanded += list(item.elements.values())
            else:
                expanded.append(item)
        result = []
        for item in expanded:
            if not isinstance(item, Instance) or not item.in_connector:
                raise StructuralError("EF006", f"`{ref.dotted}` is not a connector", ref.span)
            first = self.tree.nodes.get(_join(scope.path, ref.parts[0].name))
            outside = first is not None and first.in_connector
            if not outside and not self._connector_of_component(item, scope.path):
                raise StructuralError("EF021", f"`{ref.dotted}` must be a connector of this class or of one of "
                                      "its components (`c` or `m.c`, MLS §9.1), not one nested deeper",
                                      ref.span)
            result.append((item, not outside))
        return result

    def _connector_of_component(self, item: Instance, scope: str) -> bool:
        """Whether the outermost connector holding `item` belongs to a component directly inside `scope`."""
        outer = item
        while outer.parent is not None and self.tree.nodes[outer.parent].in_connector:
            outer = self.tree.nodes[outer.parent]
        owner = self.tree.nodes.get(outer.parent) if outer.parent is not None else None
        return owner is not None and owner.parent == scope

    def _when(self, eq: ast.WhenEquation, scope: Scope) -> None:
        from .flat import WhenAction
        branches = []
        for condition_node, body in eq.branches:
            conditions = self.when_conditions(condition_node, scope)
            actions: list[WhenAction] = []
            for inner in body:
                self.guarded(lambda e=inner, a=actions: self._when_body(e, scope, a))
            branches += [(condition, tuple(actions)) for condition in conditions]
        self.whens.append(FlatWhen(tuple(branches), scope.path, eq.span))

    def when_conditions(self, node: ast.Expr, scope: Scope) -> list:
        """The conditions of a `when` branch: one, or the elements of a vector condition. A vector's
        branch acts when any element *becomes* true (MLS 8.3.5), so each element is a branch of its
        own with the same actions; the first that rises acts (the branches of one clause exclude
        one another)."""
        self.check_condition(node, scope, "when", vector_ok=True)
        condition = self.convert(node, scope)
        if isinstance(condition, np.ndarray):
            return [symbolic.as_condition(c, node.span) for c in condition.flat]
        if symbolic.function_name(condition) is None:
            return [symbolic.as_condition(condition, node.span)]
        return [condition]

    def _when_body(self, eq, scope: Scope, actions: list) -> None:
        from .flat import WhenAction
        if isinstance(eq, ast.SimpleEquation):
            if isinstance(eq.lhs, ast.OutputTuple):  # (a, b) = f(x) in a when: each slot assigned
                outputs = self.call_outputs(eq.rhs, scope, len(eq.lhs.elements), eq.span)
                pairs = [pair for slot, value in zip(eq.lhs.elements, outputs) if slot is not None
                         for pair in _pairs(self.convert(slot, scope), value, eq.span)]
            else:
                pairs = _pairs(self.convert(eq.lhs, scope), self.convert(eq.rhs, scope), eq.span)
            for target, value in pairs:
                if not api.is_symbol(target) or target.name not in self.tree.nodes:
                    raise StructuralError("EF007", "the left side of an equation in `when` must be a variable",
                                          eq.span)
                actions.append(WhenAction("assign", target.name, symbolic.as_number(value), span=eq.span))
        elif isinstance(eq, ast.CallEquation):
            self._when_call(eq, scope, actions)
        elif isinstance(eq, ast.ForEquation):
            self._for(eq, scope, lambda e, s: self._when_body(e, s, actions))
        elif isinstance(eq, ast.IfEquation):
            self._when_if(eq, scope, actions)
        else:
            what = {ast.ConnectEquation: "`connect`", ast.WhenEquation: "a nested `when`"}.get(type(eq), "this equation")
            raise StructuralError("EF007", f"{what} is not allowed inside `when` (MLS 8.3.5)", eq.span)

    def _when_if(self, eq: ast.IfEquation, scope: Scope, actions: list) -> None:
        for condition, body in eq.branches:
            known = self._static_condition(condition, scope)
            if known is None:
                raise StructuralError("EF007", "an `if` inside `when` must have a parameter condition", eq.span)
            if known == se.true:
                for inner in body:
                    self._when_body(inner, scope, actions)
                return
        for inner in eq.else_body:
            self._when_body(inner, scope, actions)

    def _when_call(self, eq: ast.CallEquation, scope: Scope, actions: list) -> None:
        from .flat import WhenAction
        name = eq.call.func.dotted
        if name == "reinit":
            if len(eq.call.args) != 2:
                raise StructuralError("EF007", "`reinit` takes a variable and a value", eq.span)
            target = self.convert(eq.call.args[0], scope)
            if not api.is_symbol(target):
                raise StructuralError("EF007", "`reinit` needs a variable", eq.span)
            value = symbolic.as_number(self.convert(eq.call.args[1], scope))
            actions.append(WhenAction("reinit", target.name, value, span=eq.span))
        elif name == "terminate":
            message = self.convert(eq.call.args[0], scope) if eq.call.args else ""
            actions.append(WhenAction("terminate", message=symbolic.message_value(message), span=eq.span))
        elif name == "assert":
            self._call_equation(eq, scope)
        else:
            raise StructuralError("EF007", f"`{name}(...)` is not allowed inside `when`", eq.span)

    def _call_equation(self, eq: ast.CallEquation, scope: Scope) -> None:
        name = eq.call.func.dotted
        if name in ("reinit", "terminate"):
            raise StructuralError("EF007", f"`{name}` is only allowed inside `when`", eq.span)
        if name != "assert":
            raise StructuralError("EF007", f"a call to `{name}` is not an equation", eq.span)
        self.asserts.append(self.flat_assert(eq.call, scope, eq.span))

    def flat_assert(self, call: ast.Call, scope: Scope, span, guard=None) -> FlatAssert:
        """`assert(condition, message, level)` (positional or named); `guard`: the condition under which
        it is checked (the `if`s around it in an algorithm)."""
        args = list(call.args)
        named = {a.name: a.value for a in call.named_args}
        condition_node = args[0] if args else named.get("condition")
        message_node = args[1] if len(args) > 1 else named.get("message")
        level_node = args[2] if len(args) > 2 else named.get("level")
        if condition_node is None:
            raise StructuralError("EF007", "`assert` needs a condition", span)
        self.check_condition(condition_node, scope, "assert")
        condition = symbolic.as_condition(self.convert(condition_node, scope), span)
        if guard is not None and guard != se.true:
            condition = se.Or(se.Not(guard), condition)
        message = self.convert(message_node, scope) if message_node is not None else ""
        warning = isinstance(level_node, ast.ComponentRef) and level_node.dotted in (
            "AssertionLevel.warning", "warning")
        return FlatAssert(condition, symbolic.message_value(message), scope.path, span,
                          "warning" if warning else "error")

    def check_condition(self, node, scope: Scope, what: str, vector_ok: bool = False) -> None:
        """EF108 for a condition that is plainly not a Boolean scalar: a number, an arithmetic
        expression, a Real or Integer variable, an array (MLS 8.3.4, 11.2.4, 8.3.7)."""
        kind = self._value_kind(node, scope)
        if kind is None or kind == "Boolean" or (vector_ok and kind == "array"):
            return
        shown = "an array" if kind == "array" else f"{'an' if kind[0] in 'AEIOU' else 'a'} {kind}"
        raise StructuralError("EF108", f"the condition of `{what}` must be a Boolean scalar, not {shown}",
                              getattr(node, "span", None))

    def _value_kind(self, node, scope: Scope) -> str | None:
        """`Boolean`, `Real`, `Integer`, `String`, `array`, or None when not plain from the syntax."""
        if isinstance(node, ast.Number):
            return "Integer" if node.is_integer else "Real"
        if isinstance(node, ast.String):
            return "String"
        if isinstance(node, (ast.ArrayConstructor, ast.Matrix, ast.Range, ast.Comprehension)):
            return "array" if not (isinstance(node, ast.Comprehension) and node.bare) else None
        if isinstance(node, ast.BinaryOp) and node.op not in ("and", "or", "<", "<=", ">", ">=", "==", "<>"):
            return "Real"
        if isinstance(node, ast.UnaryOp) and node.op != "not":
            return "Real"
        if isinstance(node, ast.ComponentRef) and not any(p.subscripts for p in node.parts):
            try:
                target = self.builder.locate(node, scope.path, scope.lexical, scope.loop, None)
            except (StructuralError, CompileError):
                return None
            if isinstance(target, Instance) and target.is_array:
                return "array"
            if isinstance(target, Instance) and target.cls.is_builtin:
                return target.cls.name
        return None

    # ------------------------------------------------------------ checks and extras

    def _check_binding_variability(self) -> None:
        """EF023 (MLS §3.8): a constant's binding uses only constants (a function call counts as
        its arguments). A binding of `time` or of variables is EI013 (`_check_parameter_bindings`)."""
        allowed = {Variability.CONSTANT: (Variability.CONSTANT,),
                   Variability.PARAMETER: (Variability.CONSTANT, Variability.PARAMETER)}
        for variable in self.variables.values():
            if variable.binding is None or variable.variability not in allowed:
                continue
            for symbol in sorted(_binding_symbols(variable.binding), key=lambda s: s.name):
                used = self.variables.get(symbol.name)
                kind = used.variability.value if used is not None else "time" if symbol.name == "time" else None
                if used is not None and used.variability == Variability.PARAMETER \
                        and variable.variability == Variability.CONSTANT:
                    what = f"`{used.name}`, a {kind}"
                    self.error("EF023", f"the {variable.variability.value} `{variable.name}` is bound to an "
                               f"expression of {what} (MLS §3.8)", variable.span,
                               *((Note(f"`{used.name}` is declared here", used.span),) if used else ()))
                    break

    def _check_inputs(self, candidates: list[Instance]) -> None:
        """EF004: an input of a component fed by no connection, binding or equation of an ancestor."""
        if not candidates:
            return
        mentioned: dict[str, list[str]] = {}
        for equation in self.equations:
            for symbol in symbolic.free_symbols(equation.residual):
                mentioned.setdefault(symbol.name, []).append(equation.origin.component)
        for leaf in candidates:
            if leaf.mod.binding is not None:
                continue
            owner = _component_of(leaf, self.tree)
            if any(_is_ancestor(c, owner) for c in mentioned.get(leaf.path, [])):
                continue
            component = self.tree.nodes.get(owner)
            self.error("EF004", f"input `{leaf.path}` of `{owner}` has no source: connect it or give it a value",
                       component.span if component is not None and owner else leaf.span,
                       Note(f"`{leaf.path}` is declared here", leaf.span))

    def _check_parameter_bindings(self) -> None:
        """EI013: a parameter or constant bound to an expression of `time` or of variables (MLS §3.8)."""
        fixed = (Variability.PARAMETER, Variability.CONSTANT)
        for variable in self.variables.values():
            if variable.variability not in fixed or not isinstance(variable.binding, se.Basic):
                continue
            varying = sorted(s.name for s in variable.binding.free_symbols
                             if s == symbolic.TIME or s.name not in self.variables
                             or self.variables[s.name].variability not in fixed)
            if varying:
                self.error("EI013", f"the {variable.variability.value} `{variable.name}` is bound to an expression "
                           f"of {', '.join(f'`{n}`' for n in varying[:3])}, which varies during the simulation",
                           variable.span, Note("a parameter's value must be known before the simulation starts; "
                                               "declare it as a variable with an equation instead"))

    def _mark_when_targets(self) -> None:
        """A Real assigned in a `when` is discrete (Modelica §3.8.3)."""
        from dataclasses import replace
        for when in self.whens:
            for _, actions in when.branches:
                for action in actions:
                    variable = self.variables.get(action.target)
                    if action.kind == "assign" and variable is not None \
                            and variable.variability == Variability.CONTINUOUS:
                        self.variables[action.target] = replace(variable, variability=Variability.DISCRETE)

    def _experiment(self, cls: ClassRef) -> dict[str, float]:
        """StartTime, StopTime, Tolerance, Interval from `annotation(experiment(...))`, checked (EF011)."""
        body = cls.cdef.body if cls.cdef is not None else None
        annotation = body.annotation if isinstance(body, ast.LongClassBody) else None
        result: dict[str, float] = {}
        spans: dict[str, Span | None] = {}
        for name, expr, span in experiment.settings_in(annotation):
            def read(name=name, expr=expr, span=span):
                value = self.tree.evaluate(expr, "", cls, {}, "the experiment")
                spans[name] = span
                result[name] = experiment.checked_setting(name, value, expr, span)
            self.guarded(read)
        for key, message in experiment.annotation_problems(result):
            self.error("EF011", message, spans.get(key) or (annotation.span if annotation else None))
        return result


# ---------------------------------------------------------------- equation templates


def _plain_equations(info) -> bool:
    """Whether every equation of the class is a plain `lhs = rhs` (no for, if, when, connect, assert)."""
    return all(isinstance(eq, ast.SimpleEquation) for section, _ in info.equations for eq in section.equations)


class _Template:
    """The equations of one instance, with the instance's symbols ready to be renamed for another."""

    __slots__ = ("prefix", "equations", "initial", "renames")

    def __init__(self, prefix: str, equations, initial, renames) -> None:
        self.prefix = prefix
        self.equations = equations
        self.initial = initial
        self.renames = renames
        """(symbol, wrapper kind, derivative order, name suffix below the instance) per symbol."""

    @classmethod
    def build(cls, prefix: str, equations: list[FlatEquation], initial: list[FlatEquation]):
        """A template of these equations of instance `prefix`; None if one names something outside it."""
        renames = {}
        for eq in equations + initial:
            for symbol in symbolic.free_symbols(eq.residual):
                if symbol == symbolic.TIME or symbol in renames:
                    continue
                split = _split_symbol(symbol.name, prefix)
                if split is None:
                    return None
                renames[symbol] = split
        return cls(prefix, tuple(equations), tuple(initial), tuple((s, *r) for s, r in renames.items()))

    def instantiate(self, path: str) -> tuple[list[FlatEquation], list[FlatEquation]]:
        """The template's equations for instance `path`."""
        mapping = {symbol: _join_symbol(kind, order, path + suffix) for symbol, kind, order, suffix in self.renames}
        return [_renamed(eq, mapping, path) for eq in self.equations], \
            [_renamed(eq, mapping, path) for eq in self.initial]


def _split_symbol(name: str, prefix: str):
    """(wrapper kind, derivative order, suffix) of a symbol of instance `prefix`, or None."""
    kind = "pre" if name.startswith("pre(") else ""
    if kind:
        name = name[4:-1]
    base, order = symbolic.underlying(se.Symbol(name))
    if not (base.startswith(prefix + ".") or base.startswith(prefix + "[")):
        return None
    return kind, order, base[len(prefix):]


def _join_symbol(kind: str, order: int, name: str):
    symbol = symbolic.derivative_symbol(name, order)
    return symbolic.pre(symbol) if kind == "pre" else symbol


def _renamed(eq: FlatEquation, mapping: dict, path: str) -> FlatEquation:
    residual = eq.residual.xreplace(mapping)
    lhs = eq.lhs.xreplace(mapping) if isinstance(eq.lhs, se.Basic) else eq.lhs
    rhs = eq.rhs.xreplace(mapping) if isinstance(eq.rhs, se.Basic) else eq.rhs
    origin = Origin(eq.origin.kind, path, eq.origin.detail)
    return FlatEquation(residual, origin, eq.span, f"{lhs} = {rhs}" if lhs is not None else eq.text, lhs, rhs)


# ---------------------------------------------------------------- helpers


def _if_text(branches: list[tuple[object, str]]) -> str:
    """`if c1 then e1; elseif c2 then e2; else e3; end if` on one line."""
    parts = []
    for position, (condition, text) in enumerate(branches):
        if condition == se.true and position:
            parts.append(f"else {text};")
        else:
            parts.append(f"{'if' if position == 0 else 'elseif'} {symbolic.to_modelica(condition)} then {text};")
    return " ".join(parts) + " end if"


def _pairs(lhs, rhs, span: Span | None) -> list[tuple[object, object]]:
    if isinstance(lhs, str) or isinstance(rhs, str):
        raise StructuralError("EF008", "strings cannot appear in equations", span)
    if isinstance(lhs, RecordValue) or isinstance(rhs, RecordValue):
        return records.scalar_pairs(lhs, rhs, span)
    left_array, right_array = isinstance(lhs, np.ndarray), isinstance(rhs, np.ndarray)
    if not left_array and not right_array:
        return [(lhs, rhs)]
    if left_array and right_array and lhs.shape != rhs.shape:
        raise StructuralError("EF008", f"the left side of the equation is {arrays.shape_text(lhs)}, the right "
                              f"side {arrays.shape_text(rhs)}", span)
    if not (left_array and right_array):
        raise StructuralError("EF008", "an array equated to a scalar", span)
    return [pair for left, right in zip(lhs.flat, rhs.flat) for pair in _pairs(left, right, span)] \
        if lhs.size and isinstance(lhs.flat[0], RecordValue) else list(zip(lhs.flat, rhs.flat))


def _article(word: str) -> str:
    return "an" if word[:1] in "AEIOU" else "a"


def _variability(leaf: Instance) -> Variability:
    if leaf.variability == "constant":
        return Variability.CONSTANT
    if leaf.variability == "parameter":
        return Variability.PARAMETER
    if leaf.variability == "discrete" or leaf.cls.name in ("Integer", "Boolean", "String"):
        return Variability.DISCRETE
    return Variability.CONTINUOUS




def _bool(value) -> bool | None:
    return None if value is None else bool(value)


def _top_level(leaf: Instance, tree: InstanceTree) -> bool:
    """Declared in the model itself, directly or inside one of its connectors."""
    first = leaf.path.split(".")[0].split("[")[0]
    node = tree.nodes.get(first)
    return leaf.parent == "" or (node is not None and node.in_connector)


def _component_of(leaf: Instance, tree: InstanceTree) -> str:
    """Path of the component that declares `leaf` (connectors belong to their component)."""
    path = leaf.parent or ""
    while path:
        node = tree.nodes[path]
        if not node.in_connector and not node.cls.is_builtin:
            if node.is_array:
                path = node.parent or ""
                continue
            return path
        path = node.parent or ""
    return ""


def _plain_input(node: Instance) -> bool:
    """An `input` variable (not a connector) declared in a component: part of its interface."""
    return node.causality == "input" and not node.in_connector


def _binding_symbols(binding) -> set:
    """The symbols of a binding (a symengine expression, or an array of them)."""
    if isinstance(binding, np.ndarray):
        return {s for item in binding.flat for s in symbolic.free_symbols(item)}
    return symbolic.free_symbols(binding)


def _is_ancestor(ancestor: str, path: str) -> bool:
    """Whether instance `ancestor` strictly encloses instance `path` (`""` encloses everything else)."""
    if ancestor == path:
        return False
    return ancestor == "" or path.startswith(ancestor + ".") or path.startswith(ancestor + "[")


def _strip(path: str, prefix: str) -> str:
    return path[len(prefix) + 1:] if prefix and path.startswith(prefix + ".") else path


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _unique(diagnostics: list[Diagnostic]) -> list[Diagnostic]:
    seen, out = set(), []
    for diag in diagnostics:
        key = (diag.code, diag.message, diag.span)
        if key not in seen:
            seen.add(key)
            out.append(diag)
    return out


def _location(diag: Diagnostic) -> tuple:
    span = diag.span
    return (span.file, span.line, span.col) if span else ("", 0, 0)


def _value_problem(value, type_name: str) -> str | None:
    """Why `value` cannot be the value of one scalar of predefined type `type_name` (None if it can):
    an array (a leaf is one element: arrays have elements), or a Boolean for a Real or Integer."""
    if isinstance(value, np.ndarray):
        return f"is an array of size {list(value.shape)}, not one scalar"
    if isinstance(value, RecordValue):
        return f"is a record (`{value.type_name}`), not one scalar"
    if type_name in ("Real", "Integer") and isinstance(value, se.Basic) and api.is_boolean(value):
        return f"is a Boolean expression, not a {type_name}"
    return None


def _in_stream_paths(expr) -> list[str]:
    """The paths p of the `inStream(p)` variables in `expr`."""
    symbols = expr.free_symbols if isinstance(expr, se.Basic) else ()
    return [s.name[len("inStream("):-1] for s in symbols if s.name.startswith("inStream(")]


def _graph_operator(call: ast.Call) -> str | None:
    """`branch`, `root`, ... for a call of `Connections.<name>` (the built-in package, MLS 9.4), else None."""
    parts = call.func.parts
    if len(parts) == 2 and parts[0].name == "Connections" and not parts[0].subscripts:
        return parts[1].name
    return None



def _is_expandable(node: Instance) -> bool:
    """An instance (not an array) of an `expandable connector` class."""
    return not node.is_array and node.cls.cdef is not None and node.cls.cdef.expandable
