"""AST -> canonical `.mph` text, with the fewest parentheses Modelica's precedence allows.

`parse(print_module(m)) == m` for every module the parser produces (spans aside): the printer
writes every field the tree keeps. Canonical form: two-space indentation, one declaration per
line (`Real x, y;` prints as two lines, which is the same tree), elements before equation
sections before algorithm sections, `protected`/`public` where the protection changes.

Precedence levels (MLS 3.6 table 3.1, loosest first) used to decide parentheses:
1 if-expression, 2 range, 3 `or`, 4 `and`, 5 `not`, 6 relations, 7 `+ -` (unary too),
8 `* /`, 9 `^` (non-associative), 10 primaries.
"""

from __future__ import annotations

from dataclasses import replace

from . import ast

INDENT = "  "

LEVEL_IF, LEVEL_RANGE, LEVEL_OR, LEVEL_AND, LEVEL_NOT, LEVEL_REL, LEVEL_ADD, LEVEL_MUL, LEVEL_POW, LEVEL_PRIMARY = \
    range(1, 11)

BINARY_LEVELS = {
    "or": (LEVEL_OR, LEVEL_OR, LEVEL_AND),
    "and": (LEVEL_AND, LEVEL_AND, LEVEL_NOT),
    **{op: (LEVEL_REL, LEVEL_ADD, LEVEL_ADD) for op in ("<", "<=", ">", ">=", "==", "<>")},
    **{op: (LEVEL_ADD, LEVEL_ADD, LEVEL_MUL) for op in ("+", "-", ".+", ".-")},
    **{op: (LEVEL_MUL, LEVEL_MUL, LEVEL_POW) for op in ("*", "/", ".*", "./")},
    **{op: (LEVEL_POW, LEVEL_PRIMARY, LEVEL_PRIMARY) for op in ("^", ".^")},
}
"""op -> (level of the result, least level of the left operand, least level of the right one)."""

_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", "\r": "\\r", "\a": "\\a", "\b": "\\b",
            "\f": "\\f", "\v": "\\v"}


# ---------------------------------------------------------------- expressions


def print_expr(expr: ast.Expr) -> str:
    """`expr` as .mph text, parenthesised only where precedence requires."""
    return _expr(expr, LEVEL_IF)


def _level(expr) -> int:
    if isinstance(expr, ast.BinaryOp):
        return BINARY_LEVELS[expr.op][0]
    if isinstance(expr, ast.UnaryOp):
        return LEVEL_NOT if expr.op == "not" else LEVEL_ADD
    if isinstance(expr, ast.Range):
        return LEVEL_RANGE
    if isinstance(expr, ast.IfExpr):
        return LEVEL_IF
    return LEVEL_PRIMARY


def _expr(expr, least: int) -> str:
    """`expr` in a position that accepts level `least` or tighter; parenthesised otherwise."""
    text = _bare(expr)
    return f"({text})" if _level(expr) < least else text


def _bare(expr) -> str:
    printer = _PRINTERS.get(type(expr))
    if printer is None:
        raise TypeError(f"cannot print {type(expr).__name__} as an expression")
    return printer(expr)


def _binary(expr: ast.BinaryOp) -> str:
    _, left, right = BINARY_LEVELS[expr.op]
    return f"{_expr(expr.left, left)} {expr.op} {_expr(expr.right, right)}"


def _unary(expr: ast.UnaryOp) -> str:
    if expr.op == "not":
        return f"not {_expr(expr.operand, LEVEL_REL)}"
    return f"{expr.op}{_expr(expr.operand, LEVEL_MUL)}"


def _range(expr: ast.Range) -> str:
    parts = [expr.start] + ([expr.step] if expr.step is not None else []) + [expr.stop]
    return ":".join(_expr(p, LEVEL_OR) for p in parts)


def _if_expr(expr: ast.IfExpr) -> str:
    (cond, value), *rest = expr.branches
    text = f"if {print_expr(cond)} then {print_expr(value)}"
    for cond, value in rest:
        text += f" elseif {print_expr(cond)} then {print_expr(value)}"
    return text + f" else {print_expr(expr.else_value)}"


def _number(expr: ast.Number) -> str:
    if expr.is_integer:
        return str(int(expr.value))
    return repr(float(expr.value))


def print_string(value: str) -> str:
    """A Modelica string literal whose decoded value is `value`."""
    return '"' + "".join(_ESCAPES.get(c, c) for c in value) + '"'


def print_ref(ref: ast.ComponentRef) -> str:
    """`a.b[i].c`, with a leading `.` for global references."""
    parts = []
    for part in ref.parts:
        subs = f"[{', '.join(print_expr(s) for s in part.subscripts)}]" if part.subscripts else ""
        parts.append(part.name + subs)
    return ("." if ref.is_global else "") + ".".join(parts)


def _call(expr: ast.Call) -> str:
    args = [print_expr(a) for a in expr.args] + [f"{n.name} = {print_expr(n.value)}" for n in expr.named_args]
    return f"{print_ref(expr.func)}({', '.join(args)})"


def _comprehension(expr: ast.Comprehension) -> str:
    indices = ", ".join(i.name + (f" in {print_expr(i.range)}" if i.range is not None else "")
                        for i in expr.indices)
    text = f"{print_expr(expr.value)} for {indices}"
    return text if expr.bare else "{" + text + "}"


def _output_tuple(expr: ast.OutputTuple) -> str:
    return "(" + ", ".join(print_expr(e) if e is not None else "" for e in expr.elements) + ")"


def _matrix(expr: ast.Matrix) -> str:
    return "[" + "; ".join(", ".join(print_expr(e) for e in row) for row in expr.rows) + "]"


_PRINTERS = {
    ast.Number: _number,
    ast.String: lambda e: print_string(e.value),
    ast.Boolean: lambda e: "true" if e.value else "false",
    ast.Colon: lambda e: ":",
    ast.End: lambda e: "end",
    ast.ComponentRef: print_ref,
    ast.UnaryOp: _unary,
    ast.BinaryOp: _binary,
    ast.IfExpr: _if_expr,
    ast.Call: _call,
    ast.ArrayConstructor: lambda e: "{" + ", ".join(print_expr(x) for x in e.elements) + "}",
    ast.Matrix: _matrix,
    ast.Range: _range,
    ast.Comprehension: _comprehension,
    ast.OutputTuple: _output_tuple,
}


# ---------------------------------------------------------------- modifications and declarations


def print_modification(mod: ast.Modification | None) -> str:
    """`(arguments) = binding` (either part may be absent); '' for None."""
    if mod is None:
        return ""
    text = ""
    if mod.arguments or mod.binding is None:
        text = "(" + ", ".join(_argument(a) for a in mod.arguments) + ")"
    if mod.binding is not None:
        text += f" = {print_expr(mod.binding)}"
    return text


def _argument(arg: ast.Argument) -> str:
    prefix = ("each " if arg.each else "") + ("final " if arg.final else "")
    if isinstance(arg, ast.Redeclaration):
        element = arg.element
        if isinstance(element, ast.ClassDef):
            text = _class_lines(replace(element, redeclare=False), 0)[0].rstrip(";")
        else:
            text = _component(replace(element, redeclare=False)).rstrip(";")
        return "redeclare " + prefix + text
    return prefix + ".".join(arg.name) + print_modification(arg.modification) + _description(arg.description)


def _redeclaration_prefix(element) -> str:
    return ("redeclare " if element.redeclare else "") + ("replaceable " if element.replaceable else "")


def _constraint(element) -> str:
    if element.constraint is None:
        return ""
    return f" constrainedby {print_ref(element.constraint.type_name)}{print_modification(element.constraint.modification)}"


def _description(text: str, annotation: ast.Annotation | None = None) -> str:
    out = f" {print_string(text)}" if text else ""
    if annotation is not None:
        out += " " + print_annotation(annotation)
    return out


def print_annotation(annotation: ast.Annotation) -> str:
    """`annotation(...)`."""
    return "annotation(" + ", ".join(_argument(a) for a in annotation.arguments) + ")"


def _dims(dims: tuple) -> str:
    return f"[{', '.join(print_expr(d) for d in dims)}]" if dims else ""


def _type_prefix(prefix: ast.TypePrefix) -> str:
    words = (["flow"] if prefix.flow else []) + (["stream"] if prefix.stream else []) \
        + [w for w in (prefix.variability, prefix.causality) if w]
    return "".join(w + " " for w in words)


def _component(comp: ast.Component) -> str:
    return (_redeclaration_prefix(comp) + ("final " if comp.final else "") + ("inner " if comp.inner else "")
            + ("outer " if comp.outer else "")
            + _type_prefix(comp.prefix) + print_ref(comp.type_name)
            + _dims(comp.type_dims) + " " + comp.name + _dims(comp.dims)
            + print_modification(comp.modification)
            + (f" if {print_expr(comp.condition)}" if comp.condition is not None else "")
            + _description(comp.description, comp.annotation) + _constraint(comp) + ";")


def _extends(ext: ast.Extends) -> str:
    annotation = " " + print_annotation(ext.annotation) if ext.annotation else ""
    return f"extends {print_ref(ext.base)}{print_modification(ext.modification)}{annotation};"


def _import(imp: ast.Import) -> str:
    target = print_ref(imp.name)
    if imp.kind == "alias":
        target = f"{imp.alias} = {target}"
    elif imp.kind == "wildcard":
        target += ".*"
    return f"import {target}{_description(imp.description)};"


# ---------------------------------------------------------------- equations and statements


def _block(items, indent: int, printer) -> list[str]:
    lines = []
    for item in items:
        lines += printer(item, indent)
    return lines


def _print_equation(eq, indent: int) -> list[str]:
    pad = INDENT * indent
    tail = _description(eq.description) + ";"
    if isinstance(eq, ast.SimpleEquation):
        return [f"{pad}{_expr(eq.lhs, LEVEL_RANGE)} = {print_expr(eq.rhs)}{tail}"]
    if isinstance(eq, ast.ConnectEquation):
        return [f"{pad}connect({print_ref(eq.a)}, {print_ref(eq.b)}){tail}"]
    if isinstance(eq, ast.CallEquation):
        return [f"{pad}{_call(eq.call)}{tail}"]
    if isinstance(eq, ast.ForEquation):
        return _for(eq, indent, _print_equation, tail)
    if isinstance(eq, ast.IfEquation):
        return _if(eq, indent, _print_equation, tail)
    if isinstance(eq, ast.WhenEquation):
        return _when(eq, indent, _print_equation, tail)
    raise TypeError(f"cannot print {type(eq).__name__} as an equation")


def _for(node, indent: int, printer, tail: str) -> list[str]:
    pad = INDENT * indent
    indices = ", ".join(i.name + (f" in {print_expr(i.range)}" if i.range is not None else "")
                        for i in node.indices)
    return [f"{pad}for {indices} loop"] + _block(node.body, indent + 1, printer) + [f"{pad}end for{tail}"]


def _if(node, indent: int, printer, tail: str) -> list[str]:
    pad = INDENT * indent
    lines = _branches(node, indent, printer, "if", "elseif")
    if node.else_body:
        lines.append(f"{pad}else")
        lines += _block(node.else_body, indent + 1, printer)
    return lines + [f"{pad}end if{tail}"]


def _when(node, indent: int, printer, tail: str) -> list[str]:
    return _branches(node, indent, printer, "when", "elsewhen") + [f"{INDENT * indent}end when{tail}"]


def _branches(node, indent: int, printer, first: str, other: str) -> list[str]:
    """`first cond then body`, then `other cond then body` for each further branch."""
    pad = INDENT * indent
    lines = []
    for k, (cond, body) in enumerate(node.branches):
        lines.append(f"{pad}{first if k == 0 else other} {print_expr(cond)} then")
        lines += _block(body, indent + 1, printer)
    return lines


def print_statements(statements, indent: int = 0) -> list[str]:
    """The lines of a statement list (an algorithm section's body) at `indent` levels."""
    return _block(statements, indent, _print_statement)


def _print_statement(st, indent: int) -> list[str]:
    pad = INDENT * indent
    tail = _description(st.description) + ";"
    if isinstance(st, ast.Assignment):
        return [f"{pad}{_targets(st.targets)} := {print_expr(st.value)}{tail}"]
    if isinstance(st, ast.CallStatement):
        return [f"{pad}{_call(st.call)}{tail}"]
    if isinstance(st, ast.Return):
        return [f"{pad}return{tail}"]
    if isinstance(st, ast.Break):
        return [f"{pad}break{tail}"]
    if isinstance(st, ast.ForStatement):
        return _for(st, indent, _print_statement, tail)
    if isinstance(st, ast.IfStatement):
        return _if(st, indent, _print_statement, tail)
    if isinstance(st, ast.WhenStatement):
        return _when(st, indent, _print_statement, tail)
    if isinstance(st, ast.WhileStatement):
        return ([f"{pad}while {print_expr(st.condition)} loop"] + _block(st.body, indent + 1, _print_statement)
                + [f"{pad}end while{tail}"])
    raise TypeError(f"cannot print {type(st).__name__} as a statement")


def _targets(targets) -> str:
    if len(targets) == 1 and targets[0] is not None:
        return print_ref(targets[0])
    return "(" + ", ".join(print_ref(t) if t is not None else "" for t in targets) + ")"


# ---------------------------------------------------------------- classes


def print_class(cls: ast.ClassDef, indent: int = 0) -> str:
    """One class definition (without the trailing newline), nested classes included."""
    return "\n".join(_class_lines(cls, indent))


def _class_lines(cls: ast.ClassDef, indent: int) -> list[str]:
    pad = INDENT * indent
    head = (_redeclaration_prefix(cls) + ("final " if cls.final else "") + ("encapsulated " if cls.encapsulated else "")
            + ("partial " if cls.partial else "") + ("expandable " if cls.expandable else "")
            + f"{cls.restriction} {cls.name}")
    body = cls.body
    if isinstance(body, ast.ShortClassBody) and body.unspecified:
        return [f"{pad}{head} = enumeration(:){_description(cls.description, body.annotation)}{_constraint(cls)};"]
    if isinstance(body, ast.ShortClassBody) and body.literals:
        return [f"{pad}{head} = enumeration({', '.join(body.literals)}){_description(cls.description, body.annotation)};"]
    if isinstance(body, ast.ShortClassBody):
        return [f"{pad}{head} = {_type_prefix(body.prefix)}{print_ref(body.base)}{_dims(body.dims)}"
                f"{print_modification(body.modification)}{_description(cls.description, body.annotation)}"
                f"{_constraint(cls)};"]
    elements = body.elements
    if cls.extends_inherited:  # `model extends M(mods)`: the implicit clause is in the head
        head = head.replace(f" {cls.name}", f" extends {cls.name}{print_modification(elements[0].modification)}", 1)
        elements = elements[1:]
    lines = [pad + head + _description(cls.description)]
    lines += _elements(elements, indent + 1)
    for section in body.equations:
        lines.append(pad + ("initial equation" if section.initial else "equation"))
        lines += _block(section.equations, indent + 1, _print_equation)
    for section in body.algorithms:
        lines.append(pad + ("initial algorithm" if section.initial else "algorithm"))
        lines += _block(section.statements, indent + 1, _print_statement)
    if body.annotation is not None:
        lines.append(pad + INDENT + print_annotation(body.annotation) + ";")
    return lines + [f"{pad}end {body.end_name or cls.name}{_constraint(cls)};"]


def _elements(elements, indent: int) -> list[str]:
    pad = INDENT * indent
    lines, protected = [], False
    for element in elements:
        if element.protected != protected:
            protected = element.protected
            lines.append(INDENT * (indent - 1) + ("protected" if protected else "public"))
        if isinstance(element, ast.ClassDef):
            lines += _class_lines(element, indent)
        elif isinstance(element, ast.Component):
            lines.append(pad + _component(element))
        elif isinstance(element, ast.Extends):
            lines.append(pad + _extends(element))
        elif isinstance(element, ast.Import):
            lines.append(pad + _import(element))
        else:
            raise TypeError(f"cannot print {type(element).__name__} as an element")
    return lines


def print_module(module: ast.Module) -> str:
    """The whole file: `within` clause, then each class followed by `;`."""
    lines = [f"within {print_ref(module.within)};"] if module.within is not None else []
    for cls in module.classes:
        lines += _class_lines(cls, 0)
    return "\n".join(lines) + "\n"
