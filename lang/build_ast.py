"""Grammar rules -> `ast` dataclasses, applied while the LALR parser reduces (no lark tree is built).

`AstBuilder` has one method per rule (or alias) of `grammar.lark`, called as `method(span, children)`
with the children lark keeps (named tokens and values of sub-rules; anonymous keywords and
punctuation dropped, `_rules` spliced in, as lark's tree builder would) and the span of the whole
reduction. `callbacks_for(lark, builder)` gives the reduction function of every rule, which
`engine.Driver` calls: parsing needs no tree and no second pass (see benchmarks/parse_speed.py).
"""

from __future__ import annotations

import math
from dataclasses import replace

from lark import Lark

from . import ast
from .engine import Tok as Token
from .diagnostics import Diagnostic, DiagnosticSink
from .source import Span

MAX_INTEGER_DIGITS = 309
"""An integer literal with more digits than this is beyond any Real (Python would also refuse
to convert one of over 4,300 digits)."""
UNSUPPORTED_PREFIXES = {"OPERATOR"}
OUTSIDE = "is not supported by mphlang (Modelica feature outside the .mph subset)"


def _abbreviated(text: str) -> str:
    return text if len(text) <= 24 else f"{text[:10]}...{text[-6:]}"


# ---------------------------------------------------------------- intermediate values


class _Value:
    """Base of the intermediate values rules pass upward; each knows its span."""

    __slots__ = ("span",)


class Seq(_Value):
    """A list of children: element lists, equation lists, expression lists, spliced `_rules`."""

    __slots__ = ("items",)

    def __init__(self, items: list, span: Span | None):
        self.items, self.span = items, span


class Inline(Seq):
    """The value of an inlined rule (`_name`, `__anon_star`): spliced into its parent's children."""

    __slots__ = ()


class _Subscripts(Seq):
    __slots__ = ()


class _Text(_Value):
    __slots__ = ("text", "expandable")

    def __init__(self, text: str, span):
        self.text, self.span, self.expandable = text, span, False


class _Description(_Value):
    __slots__ = ("text", "annotation")

    def __init__(self, text: str, annotation, span):
        self.text, self.annotation, self.span = text, annotation, span


_NO_DESCRIPTION = _Description("", None, None)
_NO_TEXT = _Text("", None)


class _Decl(_Value):
    __slots__ = ("name", "dims", "modification", "condition", "description")

    def __init__(self, name, dims, modification, condition, description, span):
        self.name, self.dims, self.modification, self.condition = name, dims, modification, condition
        self.description, self.span = description, span


class _Condition(_Value):
    __slots__ = ("expr",)

    def __init__(self, expr, span):
        self.expr, self.span = expr, span


class _Args(_Value):
    __slots__ = ("args", "named")

    def __init__(self, args, named, span):
        self.args, self.named, self.span = args, named, span


class _Branch(_Value):
    """`elseif c then body`, `elsewhen c then body` (cond set) or `else body` (cond None)."""

    __slots__ = ("cond", "body")

    def __init__(self, cond, body, span):
        self.cond, self.body, self.span = cond, body, span


class _Marker(_Value):
    """A value that only says it is there: the leading `.` of a global name, a `within` clause."""

    __slots__ = ("kind", "value")

    def __init__(self, kind: str, value, span):
        self.kind, self.value, self.span = kind, value, span


class _Spec(_Value):
    __slots__ = ("name", "body", "description")

    def __init__(self, name, body, description, span):
        self.name, self.body, self.description, self.span = name, body, description, span


# ---------------------------------------------------------------- span arithmetic


def _start_of(value):
    """(line, col) where `value` starts, or None when it has no position (empty rule, None)."""
    if type(value) is Token:
        return value.line, value.column
    span = getattr(value, "span", None)
    return (span.line, span.col) if span is not None else None


def _end_of(value):
    if type(value) is Token:
        return value.end_line, value.end_column
    span = getattr(value, "span", None)
    return (span.end_line, span.end_col) if span is not None else None


def span_of(filename: str, raw: list) -> Span | None:
    """The span from the first positioned child of a reduction to the last.

    The common case (first and last child positioned) is written out: it runs once per reduction.
    """
    first, last = raw[0], raw[-1]
    if type(first) is Token:
        line, col = first.line, first.column
    else:
        span = getattr(first, "span", None)
        if span is None:
            return _span_scanning(filename, raw)
        line, col = span.line, span.col
    if type(last) is Token:
        return Span(filename, line, col, last.end_line, last.end_column)
    span = getattr(last, "span", None)
    if span is None:
        return _span_scanning(filename, raw)
    return Span(filename, line, col, span.end_line, span.end_col)


def _span_scanning(filename: str, raw: list) -> Span | None:
    start = end = None
    for value in raw:
        start = _start_of(value)
        if start is not None:
            break
    if start is None:
        return None
    for value in reversed(raw):
        end = _end_of(value)
        if end is not None:
            break
    return Span(filename, start[0], start[1], end[0], end[1])


# ---------------------------------------------------------------- reduction functions


def callbacks_for(parser: Lark, builder: "AstBuilder") -> dict:
    """The reduction function of every rule of `parser`'s grammar, calling `builder`'s methods."""
    return {rule: _callback(rule, builder) for rule in parser.rules}


def _callback(rule, builder: "AstBuilder"):
    """The reduction function of one grammar rule (see lark's ChildFilterLALR for the model)."""
    name = rule.alias or rule.origin.name
    keep = [(i, not sym.is_term and sym.name.startswith("_"))
            for i, sym in enumerate(rule.expansion) if not (sym.is_term and sym.filter_out)]
    expand1 = bool(rule.options.expand1) and not rule.alias
    if len(rule.expansion) == 1 and keep == [(0, False)] and expand1:
        return UNIT
    method = None if name.startswith("_") else getattr(builder, name, None)
    if method is None and not (expand1 or name.startswith("_")):
        raise TypeError(f"AstBuilder has no method for grammar rule `{name}`")

    finish = _finisher(builder, method, expand1)
    indices = [i for i, _ in keep]
    every_child = indices == list(range(len(rule.expansion)))
    if method is not None and not expand1 and not any(splice for _, splice in keep) and rule.expansion:
        return _direct(builder, method, None if every_child else indices)
    if any(splice for _, splice in keep):
        def reduce(raw):
            children: list = []
            for i, splice in keep:
                value = raw[i]
                if not splice:
                    children.append(value)
                elif children:
                    children += value.items
                else:
                    children = value.items  # reuse the left-recursive list: O(1) per item
            return finish(raw, children)
    elif every_child:
        def reduce(raw):  # every child kept: the common case of operators and references
            return finish(raw, raw)
    else:
        def reduce(raw):
            return finish(raw, [raw[i] for i in indices])
    return reduce


def _direct(builder: "AstBuilder", method, indices: list[int] | None):
    """The reduction of a plain rule (the most common kind): its method on the kept children."""
    if indices is None:
        def reduce(raw):
            return method(span_of(builder.filename, raw), raw)
    else:
        def reduce(raw):
            return method(span_of(builder.filename, raw), [raw[i] for i in indices])
    return reduce


def _finisher(builder: "AstBuilder", method, expand1: bool):
    """The last step of a reduction: pass a single child up (`?rule`) or call the rule's method."""
    def finish(raw, children):
        if expand1 and len(children) == 1:
            return children[0]
        span = span_of(builder.filename, raw) if raw else None
        if method is None:
            return Inline(children, span)
        return method(span, children)
    return finish


def UNIT(raw):  # noqa: N802 - a constant-like sentinel the driver recognises
    """The callback of a unit rule `?a: b`: the value passes through (the driver skips the call)."""
    return raw[0]


# ---------------------------------------------------------------- small helpers


def decode_string(literal: str) -> str:
    """The value of a Modelica string literal (with quotes), escapes decoded (MLS 2.4.6)."""
    body = literal[1:-1]
    if "\\" not in body:
        return body
    out, i = [], 0
    while i < len(body):
        c = body[i]
        if c == "\\" and i + 1 < len(body):
            out.append(_ESCAPES.get(body[i + 1], body[i + 1]))
            i += 2
        else:
            out.append(c)
            i += 1
    return "".join(out)


_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", "a": "\a", "b": "\b", "f": "\f", "v": "\v",
            "\\": "\\", '"': '"', "'": "'", "?": "?"}


def _of_type(children, kind):
    """The first child that is an instance of `kind`, or None."""
    for child in children:
        if isinstance(child, kind):
            return child
    return None


def _tokens(children, *types: str) -> list[Token]:
    return [c for c in children if isinstance(c, Token) and c.type in types]


def _description(children) -> _Description:
    last = children[-1] if children else None
    return last if isinstance(last, _Description) else _NO_DESCRIPTION


def _prefix_and_type(children) -> tuple:
    """(TypePrefix, type name, the children after them) from `[type_prefix] type_specifier ...`.

    Without prefix words the TypePrefix is the default one, with an empty span just before the type.
    """
    if isinstance(children[0], ast.TypePrefix):
        return children[0], children[1], children[2:]
    type_name = children[0]
    at = type_name.span
    return ast.TypePrefix(span=Span(at.file, at.line, at.col, at.line, at.col)), type_name, children[1:]


def _dims(children) -> tuple:
    subs = _of_type(children, _Subscripts)
    return tuple(subs.items) if subs is not None else ()


# ---------------------------------------------------------------- the builder


class AstBuilder:
    """One method per grammar rule; checks that need more than the grammar (end names, unsupported parts)."""

    def __init__(self) -> None:
        self.filename = "<string>"
        self.sink = DiagnosticSink()
        self.pending: list[Diagnostic] = []
        """Unsupported constructs met since the last class was completed (see `_unsupported`)."""

    def reset(self, filename: str, sink: DiagnosticSink) -> None:
        """Start a new file."""
        self.filename, self.sink, self.pending = filename, sink, []

    def _token_span(self, token: Token) -> Span:
        return Span(self.filename, token.line, token.column, token.end_line, token.end_column)

    def _unsupported(self, token: Token, message: str | None = None) -> None:
        """Note a construct outside the subset; the class holding it carries the error (`ClassDef.unsupported`).

        Reductions run bottom-up, so the innermost class completed after the
        construct is the one that holds it: the error is reported only if that
        class is used, and a file is not refused for a class no model needs.
        """
        self.pending.append(Diagnostic("EP014", message or f"`{token.value}` {OUTSIDE}", self._token_span(token)))

    def _claim_unsupported(self, span: Span | None) -> tuple[Diagnostic, ...]:
        """The pending diagnostics written inside `span` (a class just completed); the others stay."""
        if span is None:
            claimed, self.pending = tuple(self.pending), []
            return claimed
        start, end = (span.line, span.col), (span.end_line, span.end_col)
        inside = [d for d in self.pending if start <= (d.span.line, d.span.col) < end]
        self.pending = [d for d in self.pending if d not in inside]
        return tuple(inside)

    # -- file and classes

    def start(self, span, children):
        within = None
        classes = []
        for child in children:
            if isinstance(child, _Marker):
                within = child.value
            else:
                classes.append(child)
        self.sink.diagnostics += self._claim_unsupported(None)  # outside every class: nothing to defer to
        return ast.Module(tuple(classes), within, self.filename, span=span)

    def within_clause(self, span, children):
        return _Marker("within", children[0] if children else None, span)

    def stored_class(self, span, children):
        cls = children[-1]
        return replace(cls, final=True) if len(children) > 1 else cls

    def class_definition(self, span, children):
        flags = {t.type for t in _tokens(children[:-2], "ENCAPSULATED", "PARTIAL")}
        restriction, spec = children[-2], children[-1]
        whole = restriction.span.to(span) if span is not None else restriction.span  # from the first keyword
        return ast.ClassDef(spec.name, restriction.text, spec.body, partial="PARTIAL" in flags,
                            encapsulated="ENCAPSULATED" in flags, description=spec.description,
                            expandable=restriction.expandable,
                            unsupported=self._claim_unsupported(whole), span=span)

    def class_restriction(self, span, children):
        for token in children[:-1]:
            if token.type != "EXPANDABLE":
                self._unsupported(token)
        main = children[-1]
        if main.type == "OPERATOR":
            self._unsupported(main)
        text = _Text(main.value if main.value in ast.RESTRICTIONS else "class", span)
        text.expandable = any(t.type == "EXPANDABLE" for t in children[:-1])
        return text

    def long_class_specifier(self, span, children):
        name, body, end_name = children[0], children[-2], children[-1]
        description = children[1] if len(children) == 4 else _NO_TEXT
        if end_name.value != name.value:
            self.sink.error("EP003", f"`end {end_name.value};` does not match the class name `{name.value}`"
                            f" (write `end {name.value};`)", self._token_span(end_name))
        # an empty class has no composition text: its body spans the whole specifier instead
        body = replace(body, end_name=end_name.value, span=body.span or span)
        return _Spec(name.value, body, description.text, span)

    def extends_class_specifier(self, span, children):
        """`model extends M(mods) ... end M`: class M with an implicit first `extends` of the inherited M."""
        name, body, end_name = children[0], children[-2], children[-1]
        description = next((c.text for c in children[1:-2] if isinstance(c, _Text)), "")
        if end_name.value != name.value:
            self.sink.error("EP003", f"`end {end_name.value};` does not match the class name `{name.value}`"
                            f" (write `end {name.value};`)", self._token_span(end_name))
        base = ast.ComponentRef((ast.RefPart(name.value, span=self._token_span(name)),), span=self._token_span(name))
        implicit = ast.Extends(base, _of_type(children[1:-2], ast.Modification), inherited=True,
                               span=self._token_span(name))
        body = replace(body, elements=(implicit,) + body.elements, end_name=end_name.value, span=body.span or span)
        return _Spec(name.value, body, description, span)

    def short_class_specifier(self, span, children):
        name, rest = children[0], children[1:]
        prefix, base, rest = _prefix_and_type(rest)
        desc = _description(children)
        body = ast.ShortClassBody(base, prefix, _dims(rest), _of_type(rest, ast.Modification), desc.annotation,
                                  span=span)
        return _Spec(name.value, body, desc.text, span)

    def enum_class_specifier(self, span, children):
        literals = next((c for c in children[2:] if isinstance(c, tuple)), ())
        unspecified = any(isinstance(c, Token) and c.type == "ENUM_UNSPECIFIED" for c in children)
        if unspecified:  # only a redeclared one can be used (MLS 4.8.5.3)
            self._unsupported(children[1], f"`enumeration(:)` that is not redeclared {OUTSIDE[3:]}")
        description = _description(children)
        body = ast.ShortClassBody(ast.ComponentRef((ast.RefPart("Integer"),)), annotation=description.annotation,
                                  literals=literals, unspecified=unspecified, span=span)
        return _Spec(children[0].value, body, description.text, span)

    def enum_list(self, span, children):
        return children[0] if len(children) == 1 and isinstance(children[0], Token) else tuple(children)

    def enum_literal(self, span, children):
        return children[0].value

    def composition(self, span, children):
        elements, equations, algorithms, annotation = [], [], [], None
        for child in children:
            if isinstance(child, Seq):
                elements += child.items
            elif isinstance(child, ast.EquationSection):
                equations.append(child)
            elif isinstance(child, ast.AlgorithmSection):
                algorithms.append(child)
            elif isinstance(child, ast.Annotation):
                annotation = child
        return ast.LongClassBody(tuple(elements), tuple(equations), tuple(algorithms), annotation, span=span)

    def class_annotation(self, span, children):
        return children[0]

    def element_list(self, span, children):
        elements = []
        for child in children:
            if isinstance(child, Seq):
                elements += child.items
            else:
                elements.append(child)
        return Seq(elements, span)

    def public_section(self, span, children):
        return children[0]

    def protected_section(self, span, children):
        return Seq([replace(e, protected=True) for e in children[0].items], span)

    def equation_section(self, span, children):
        initial = isinstance(children[0], Token) and children[0].type == "INITIAL_EQUATION"
        return ast.EquationSection(tuple(children[-1].items), initial, span=span)

    def algorithm_section(self, span, children):
        initial = isinstance(children[0], Token) and children[0].type == "INITIAL_ALGORITHM"
        return ast.AlgorithmSection(tuple(children[-1].items), initial, span=span)

    def external_clause(self, span, children):
        self._unsupported(children[0])
        return None

    def external_call(self, span, children):
        return None

    # -- elements

    def element_prefix(self, span, children):
        token = children[0]
        if token.type in UNSUPPORTED_PREFIXES:
            self._unsupported(token)
        return token

    def class_element(self, span, children):
        for token in _tokens(children, "INNER", "OUTER"):  # only components are inner or outer here
            self._unsupported(token, f"`{token.value}` on a class {OUTSIDE}")
        cls = _of_type(children, ast.ClassDef)
        return replace(cls, final=cls.final or bool(_tokens(children, "FINAL")),
                       replaceable=bool(_tokens(children, "REPLACEABLE")),
                       redeclare=bool(_tokens(children, "REDECLARE")),
                       constraint=_of_type(children, ast.Constraint))

    def constraining_clause(self, span, children):
        return ast.Constraint(children[1], _of_type(children, ast.Modification), span=span)

    def element_redeclaration(self, span, children):
        """`redeclare [each] [final] element` in a modification."""
        flags = {t.type for t in _tokens(children, "EACH", "FINAL")}
        element = children[-1]
        if isinstance(element, ast.Redeclaration):  # `redeclare replaceable ...`
            element = element.element
        return ast.Redeclaration(replace(element, redeclare=True), "EACH" in flags, "FINAL" in flags, span=span)

    def element_replaceable(self, span, children):
        element = replace(children[1], replaceable=True, constraint=_of_type(children, ast.Constraint))
        return ast.Redeclaration(element, span=span)

    def replaceable_argument(self, span, children):
        """`[each] [final] replaceable element` in a modification redeclares it too (MLS 7.3)."""
        flags = {t.type for t in _tokens(children, "EACH", "FINAL")}
        found = children[-1]
        return ast.Redeclaration(replace(found.element, redeclare=True), "EACH" in flags, "FINAL" in flags,
                                 span=span)

    def redeclaration_argument(self, span, children):
        return children[0]

    def short_class_definition(self, span, children):
        partial = bool(_tokens(children, "PARTIAL"))
        restriction, spec = children[-2], children[-1]
        return ast.ClassDef(spec.name, restriction.text, spec.body, partial=partial, description=spec.description,
                            span=span)

    def component_clause1(self, span, children):
        rest = [c for c in children if not isinstance(c, Token) and c is not None]
        prefix, type_name, rest = _prefix_and_type(rest)
        d = rest[-1]
        return ast.Component(d.name, type_name, prefix, False, d.dims, (), d.modification, d.description.text,
                             d.description.annotation, condition=d.condition, span=d.span)

    def import_alias(self, span, children):
        return ast.Import(children[1], "alias", children[0].value, _description(children).text, span=span)

    def import_wildcard(self, span, children):
        return ast.Import(children[0], "wildcard", None, _description(children).text, span=span)

    def import_multiple(self, span, children):
        """`import A.B.{C, D};` is `import A.B.C; import A.B.D;` (MLS §13.2.1)."""
        package, names = children[0], _of_type(children, Seq)
        text = _description(children).text
        return Seq([ast.Import(ast.ComponentRef(package.parts + (ast.RefPart(n.value, span=self._token_span(n)),),
                                                span=package.span.to(self._token_span(n))),
                               "single", None, text, span=span) for n in names.items], span)

    def import_names(self, span, children):
        return Seq(list(children), span)

    def import_single(self, span, children):
        return ast.Import(children[0], "single", None, _description(children).text, span=span)

    def extends_clause(self, span, children):
        return ast.Extends(children[0], _of_type(children, ast.Modification),
                           _of_type(children, ast.Annotation), span=span)

    def component_clause(self, span, children):
        final = bool(_tokens(children, "FINAL"))
        rest = [c for c in children if not isinstance(c, (Token, ast.Constraint)) and c is not None]
        prefix, type_name, rest = _prefix_and_type(rest)
        decls = rest[-1]
        type_dims = _dims(rest[:-1])
        inner, outer = bool(_tokens(children, "INNER")), bool(_tokens(children, "OUTER"))
        replaceable, redeclare = bool(_tokens(children, "REPLACEABLE")), bool(_tokens(children, "REDECLARE"))
        constraint = _of_type(children, ast.Constraint)
        return Seq([ast.Component(d.name, type_name, prefix, final, d.dims, type_dims, d.modification,
                                  d.description.text, d.description.annotation, inner=inner, outer=outer,
                                  condition=d.condition, replaceable=replaceable, redeclare=redeclare,
                                  constraint=constraint, span=d.span)
                    for d in decls.items], span)

    def type_prefix(self, span, children):
        flow, stream, variability, causality = False, False, None, None
        for token in children:
            if token.type in ("STREAM", "FLOW"):
                if flow or stream:
                    self.sink.error("EP015", "`flow` and `stream` on one declaration (MLS 4.4.2.2)",
                                    self._token_span(token))
                flow, stream = flow or token.type == "FLOW", stream or token.type == "STREAM"
            elif token.type in ("INPUT", "OUTPUT"):
                causality = self._single(causality, token, "causality")
            else:
                variability = self._single(variability, token, "variability")
        return ast.TypePrefix(flow, variability, causality, stream, span=span)

    def _single(self, previous: str | None, token: Token, what: str) -> str:
        if previous is not None:
            self.sink.error("EP015", f"a second {what} prefix `{token.value}` (already `{previous}`)",
                            self._token_span(token))
        return token.value

    def type_prefix_word(self, span, children):
        return children[0]

    def component_list(self, span, children):
        return Seq(children, span)

    def component_declaration(self, span, children):
        condition = _of_type(children, _Condition)
        return _Decl(children[0].value, _dims(children), _of_type(children, ast.Modification),
                     condition.expr if condition is not None else None, _description(children), span)

    def condition_attribute(self, span, children):
        return _Condition(children[-1], span)

    # -- modifications

    def modification(self, span, children):
        binding = children[1] if len(children) > 1 else None
        return ast.Modification(children[0].arguments, binding, span=span)

    def binding(self, span, children):
        return ast.Modification((), children[0], span=span)

    def class_modification(self, span, children):
        return ast.Modification(tuple(c for c in children if c is not None), None, span=span)

    def argument(self, span, children):
        flags = {t.type for t in _tokens(children, "EACH", "FINAL")}
        name = _of_type(children, ast.ComponentRef)
        text = children[-1].text if isinstance(children[-1], _Text) else ""
        return ast.ElementModification(tuple(p.name for p in name.parts), _of_type(children, ast.Modification),
                                       "EACH" in flags, "FINAL" in flags, text, span=span)

    def annotation_clause(self, span, children):
        return ast.Annotation(children[0].arguments, span=span)

    def description(self, span, children):
        if isinstance(children[0], ast.Annotation):
            return _Description("", children[0], span)
        return _Description(children[0].text, children[1] if len(children) > 1 else None, span)

    def description_string(self, span, children):
        return _Text("".join(decode_string(t.value) for t in children), span)

    # -- equations

    def equation_list(self, span, children):
        return Seq(children, span)

    statement_list = equation_list
    for_indices = equation_list
    expression_list = equation_list

    def simple_equation(self, span, children):
        return ast.SimpleEquation(children[0], children[1], _description(children).text, span=span)

    def call_equation(self, span, children):
        return ast.CallEquation(self._call(children[0], children[1]), _description(children).text, span=span)

    def connect_equation(self, span, children):
        return ast.ConnectEquation(children[0], children[1], _description(children).text, span=span)

    def _branches(self, children):
        """(condition, body) pairs and the else body of `if c then b elseif ... else ...`."""
        branches = [(children[0], tuple(children[1].items))]
        else_body = ()
        for child in children[2:]:
            if isinstance(child, _Branch):
                if child.cond is None:
                    else_body = tuple(child.body.items)
                else:
                    branches.append((child.cond, tuple(child.body.items)))
        return tuple(branches), else_body

    def if_equation(self, span, children):
        branches, else_body = self._branches(children)
        return ast.IfEquation(branches, else_body, _description(children).text, span=span)

    def elseif_equation(self, span, children):
        return _Branch(children[0], children[1], span)

    def else_equation(self, span, children):
        return _Branch(None, children[0], span)

    elsewhen_equation = elseif_equation
    elseif_statement = elseif_equation
    else_statement = else_equation
    elsewhen_statement = elseif_equation

    def for_equation(self, span, children):
        return ast.ForEquation(tuple(children[0].items), tuple(children[1].items), _description(children).text,
                               span=span)

    def when_equation(self, span, children):
        return ast.WhenEquation(self._branches(children)[0], _description(children).text, span=span)

    def for_index(self, span, children):
        return ast.ForIndex(children[0].value, children[1] if len(children) > 1 else None, span=span)

    # -- statements

    def assignment(self, span, children):
        return ast.Assignment((children[0],), children[1], _description(children).text, span=span)

    def multi_assignment(self, span, children):
        targets = tuple(c.value for c in children if isinstance(c, _Marker))
        return ast.Assignment(targets, _of_type(children, ast.Call), _description(children).text, span=span)

    def output_target(self, span, children):
        return _Marker("target", children[0] if children else None, span)

    def call_statement(self, span, children):
        return ast.CallStatement(self._call(children[0], children[1]), _description(children).text, span=span)

    def if_statement(self, span, children):
        branches, else_body = self._branches(children)
        return ast.IfStatement(branches, else_body, _description(children).text, span=span)

    def for_statement(self, span, children):
        return ast.ForStatement(tuple(children[0].items), tuple(children[1].items), _description(children).text,
                                span=span)

    def while_statement(self, span, children):
        return ast.WhileStatement(children[0], tuple(children[1].items), _description(children).text, span=span)

    def when_statement(self, span, children):
        return ast.WhenStatement(self._branches(children)[0], _description(children).text, span=span)

    def return_statement(self, span, children):
        return ast.Return(_description(children).text, span=span)

    def break_statement(self, span, children):
        return ast.Break(_description(children).text, span=span)

    # -- expressions

    def if_expression(self, span, children):
        branches = [(children[0], children[1])] + [(b.cond, b.body) for b in children[2:-1]]
        return ast.IfExpr(tuple(branches), children[-1], span=span)

    def elseif_expression(self, span, children):
        return _Branch(children[0], children[1], span)

    def range(self, span, children):
        if len(children) == 2:
            return ast.Range(children[0], children[1], span=span)
        return ast.Range(children[0], children[2], children[1], span=span)

    def binary(self, span, children):
        left, op, right = children
        return ast.BinaryOp(op.value, left, right, span=span)

    def unary(self, span, children):
        op, operand = children
        return ast.UnaryOp(op.value, operand, span=span)

    def number(self, span, children):
        text = children[0].value
        real = "." in text or "e" in text or "E" in text
        if real and not math.isfinite(float(text)) or not real and len(text.lstrip("0")) > MAX_INTEGER_DIGITS:
            self.sink.error("EP019", f"the number `{_abbreviated(text)}` is too large (a Real goes up to about "
                            "1.8e308)", span)
            return ast.Number(0.0 if real else 0, not real, span=span)
        if real:
            return ast.Number(float(text), False, span=span)
        return ast.Number(int(text), True, span=span)

    def string(self, span, children):
        return ast.String(decode_string(children[0].value), span=span)

    def true(self, span, children):
        return ast.Boolean(True, span=span)

    def false(self, span, children):
        return ast.Boolean(False, span=span)

    def end(self, span, children):
        return ast.End(span=span)

    def colon(self, span, children):
        return ast.Colon(span=span)

    def array(self, span, children):
        return ast.ArrayConstructor(tuple(children[0].items), span=span)

    def matrix(self, span, children):
        return ast.Matrix(tuple(tuple(row.items) for row in children), span=span)

    def comprehension(self, span, children):
        return ast.Comprehension(children[0], tuple(children[-1].items), span=span)

    def output_tuple(self, span, children):
        return ast.OutputTuple(tuple(c.value for c in children), span=span)

    def tuple_item(self, span, children):
        return _Marker("item", children[0] if children else None, span)

    def call(self, span, children):
        return self._call(children[0], children[1])

    def _call(self, func: ast.ComponentRef, args: _Args) -> ast.Call:
        span = func.span.to(args.span) if func.span and args.span else func.span
        return ast.Call(func, args.args, args.named, span=span)

    def function_call_args(self, span, children):
        positional, named = [], []
        for arg in children:
            if isinstance(arg, ast.NamedArg):
                named.append(arg)
            else:
                if named:
                    self.sink.error("EP017", "a positional argument cannot follow a named one", arg.span)
                positional.append(arg)
        return _Args(tuple(positional), tuple(named), span)

    def reduction_args(self, span, children):
        iterator = ast.Comprehension(children[0], tuple(children[-1].items), bare=True, span=span)
        return _Args((iterator,), (), span)

    def named_argument(self, span, children):
        return ast.NamedArg(children[0].value, children[1], span=span)

    def component_reference(self, span, children):
        is_global = isinstance(children[0], _Marker)
        parts = tuple(children[1:]) if is_global else tuple(children)
        return ast.ComponentRef(parts, is_global, span=span)

    def ref_part(self, span, children):
        subs = tuple(children[1].items) if len(children) > 1 else ()
        return ast.RefPart(children[0].value, subs, span=span)

    def global_dot(self, span, children):
        return _Marker("global", None, span)

    def type_specifier(self, span, children):
        is_global = isinstance(children[0], _Marker)
        parts = tuple(ast.RefPart(t.value, span=self._token_span(t)) for t in children if isinstance(t, Token))
        return ast.ComponentRef(parts, is_global, span=span)

    name = type_specifier

    def array_subscripts(self, span, children):
        return _Subscripts(children, span)
