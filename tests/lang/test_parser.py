"""One test per SPEC §1 construct: the parser builds exactly the expected `ast` node."""

from __future__ import annotations

import pytest
from lang_helpers import element, elements, equation, expr, model, num, ref, statement

from mphlang.lang import ast
from mphlang.lang.parser import parse

# ---------------------------------------------------------------- 1.1 classes


@pytest.mark.parametrize("restriction", ["package", "model", "block", "connector", "record", "type",
                                         "function", "class"])
def test_every_restriction_parses_as_a_long_class(restriction):
    cls = model("", restriction)
    assert cls.restriction == restriction and cls.name == "M" and cls.body.end_name == "M"


def test_partial_final_encapsulated_and_description():
    (cls,) = parse('final encapsulated partial model M "the model" end M;').classes
    assert (cls.partial, cls.final, cls.encapsulated, cls.description) == (True, True, True, "the model")


def test_nested_classes_keep_declaration_order():
    cls = model("model A end A; connector B Real v; end B; Real x;")
    assert [type(e).__name__ for e in cls.body.elements] == ["ClassDef", "ClassDef", "Component"]
    assert cls.body.elements[1].restriction == "connector"


def test_short_type_class_with_modifier_and_description():
    cls = element('type Voltage = Real(unit = "V") "electric potential";')
    assert cls.restriction == "type" and cls.description == "electric potential"
    assert cls.body == ast.ShortClassBody(ref("Real"), modification=ast.Modification((
        ast.ElementModification(("unit",), ast.Modification((), ast.String("V"))),)))


def test_short_connector_class_with_causal_prefix():
    cls = element("connector RealInput = input Real;")
    assert cls.body.prefix == ast.TypePrefix(causality="input") and cls.body.base == ref("Real")


def test_short_class_with_array_dims():
    assert element("type Vec = Real[3];").body.dims == (num(3),)


def test_extends_with_modifiers_several_per_class():
    ext = elements("extends A(x = 1); extends B.C;")
    assert ext[0] == ast.Extends(ref("A"), ast.Modification((ast.ElementModification(
        ("x",), ast.Modification((), num(1))),)))
    assert ext[1] == ast.Extends(ref("B.C"))


@pytest.mark.parametrize("text, kind, alias", [
    ("import A.B.C;", "single", None),
    ("import A.B.*;", "wildcard", None),
    ("import X = A.B;", "alias", "X"),
])
def test_three_import_forms(text, kind, alias):
    imp = element(text)
    assert (imp.kind, imp.alias) == (kind, alias)
    assert imp.name == (ref("A.B.C") if kind == "single" else ref("A.B"))


def test_import_of_several_names_is_one_single_import_each():
    """MLS §13.2.1: `import A.B.{C, D};` imports `A.B.C` and `A.B.D`."""
    imports = elements("import A.B.{C, D} \"two\";")
    assert imports == (ast.Import(ref("A.B.C"), "single", None, "two"), ast.Import(ref("A.B.D"), "single", None, "two"))
    assert (imports[1].name.parts[-1].span.line, imports[1].name.parts[-1].span.col) == (2, 16)


def test_within_clause_and_several_classes():
    module = parse("within A.B; model M end M; model N end N;")
    assert module.within == ref("A.B") and [c.name for c in module.classes] == ["M", "N"]


def test_comments_are_ignored_and_description_strings_kept():
    cls = model('// line comment\n /* block\n comment */ Real x "desc" /* after */; // end')
    assert cls.body.elements[0].description == "desc"


def test_description_strings_concatenate_with_plus():
    assert element('Real x "a" + "b";').description == "ab"


def test_protected_and_public_sections_mark_elements():
    comps = elements("Real a; protected Real b; model Inner end Inner; public Real c;")
    assert [e.protected for e in comps] == [False, True, True, False]


def test_class_annotation_is_kept_as_data():
    cls = model("equation x = 1; annotation(experiment(StopTime = 10, Tolerance = 1e-6));")
    (experiment,) = cls.body.annotation.arguments
    assert experiment.name == ("experiment",)
    stop, tol = experiment.modification.arguments
    assert (stop.name, stop.modification.binding) == (("StopTime",), num(10))
    assert tol.modification.binding == ast.Number(1e-6, False)


# ---------------------------------------------------------------- 1.2 declarations


@pytest.mark.parametrize("text, prefix", [
    ("parameter Real x;", ast.TypePrefix(variability="parameter")),
    ("constant Real x;", ast.TypePrefix(variability="constant")),
    ("discrete Real x;", ast.TypePrefix(variability="discrete")),
    ("input Real x;", ast.TypePrefix(causality="input")),
    ("output Real x;", ast.TypePrefix(causality="output")),
    ("flow Real x;", ast.TypePrefix(flow=True)),
    ("flow input Real x;", ast.TypePrefix(flow=True, causality="input")),
    ("parameter input Real x;", ast.TypePrefix(variability="parameter", causality="input")),
])
def test_declaration_prefixes(text, prefix):
    assert element(text).prefix == prefix


def test_final_prefix_on_declaration():
    comp = element("final parameter Real x = 1;")
    assert comp.final and comp.prefix.variability == "parameter"


@pytest.mark.parametrize("type_name", ["Real", "Integer", "Boolean", "String", "Modelica.Units.SI.Voltage"])
def test_types_builtin_and_user(type_name):
    assert element(f"parameter {type_name} x;").type_name == ref(type_name)


def test_global_type_name():
    assert element("Real x = .Modelica.Constants.pi;").modification.binding.is_global


def test_attributes_with_state_select():
    comp = element("Real x(start = 1, fixed = true, min = 0, max = 2, nominal = 1, unit = \"m\", "
                   "displayUnit = \"mm\", stateSelect = StateSelect.prefer);")
    names = [a.name[0] for a in comp.modification.arguments]
    assert names == ["start", "fixed", "min", "max", "nominal", "unit", "displayUnit", "stateSelect"]
    assert comp.modification.arguments[-1].modification.binding == ref("StateSelect.prefer")


def test_binding_of_parameter_and_of_variable():
    r, v = elements("parameter Real R = 1; Real v = p.v - n.v;")
    assert r.modification == ast.Modification((), num(1))
    assert v.modification.binding == ast.BinaryOp("-", ref("p.v"), ref("n.v"))


def test_several_declarations_share_prefix_and_type():
    x, y = elements("parameter Real x = 1, y[2] \"why\";")
    assert (x.name, y.name, y.dims, y.description) == ("x", "y", (num(2),), "why")
    assert x.prefix == y.prefix and x.type_name == y.type_name


def test_arrays_matrix_binding_and_type_dims():
    a, b = elements("parameter Real A[2, 2] = [1, 2; 3, 4]; Real[3] b;")
    assert a.dims == (num(2), num(2))
    assert a.modification.binding == ast.Matrix(((num(1), num(2)), (num(3), num(4))))
    assert b.type_dims == (num(3),) and b.dims == ()


def test_component_array_with_each_modifier():
    comp = element("Mass m[N](each m = 1);")
    (arg,) = comp.modification.arguments
    assert comp.dims == (ref("N"),) and arg.each and arg.name == ("m",)


def test_nested_and_dotted_modifiers_with_final():
    comp = element("Resistor r(R = 10, p(v(start = 0)), final p.v.start = 0 \"d\");")
    r, p, dotted = comp.modification.arguments
    assert r.modification.binding == num(10)
    assert p.modification.arguments[0].modification.arguments[0].name == ("start",)
    assert dotted.name == ("p", "v", "start") and dotted.final and dotted.description == "d"


def test_modifier_with_arguments_and_binding():
    comp = element("Real x(start = 1) = 2;")
    assert comp.modification.binding == num(2) and comp.modification.arguments[0].name == ("start",)


def test_declaration_annotation_kept():
    comp = element('Real x "d" annotation(Dialog(group = "g"));')
    assert comp.annotation.arguments[0].name == ("Dialog",) and comp.description == "d"


# ---------------------------------------------------------------- 1.3 equations


def test_simple_equation_with_description():
    assert equation('x = y "why";') == ast.SimpleEquation(ref("x"), ref("y"), "why")


def test_connect_on_array_elements():
    eq = equation("connect(a[1].p, b.n[i]);")
    assert eq == ast.ConnectEquation(ast.ComponentRef((ast.RefPart("a", (num(1),)), ast.RefPart("p"))),
                                     ref("b.n", ref("i")))


def test_nested_for_with_ranges_and_array():
    eq = equation("for i in 1:N, j in 1:2:7 loop for k in {1, 2} loop connect(a[i], b[k]); end for; end for;")
    i, j = eq.indices
    assert i == ast.ForIndex("i", ast.Range(num(1), ref("N")))
    assert j == ast.ForIndex("j", ast.Range(num(1), num(7), num(2)))
    (inner,) = eq.body
    assert inner.indices[0].range == ast.ArrayConstructor((num(1), num(2)))
    assert isinstance(inner.body[0], ast.ConnectEquation)


def test_if_equation_branches():
    eq = equation("if a then x = 1; elseif b then x = 2; y = 3; else x = 4; end if;")
    assert [c for c, _ in eq.branches] == [ref("a"), ref("b")]
    assert len(eq.branches[1][1]) == 2 and eq.else_body == (ast.SimpleEquation(ref("x"), num(4)),)


def test_when_elsewhen_with_reinit_and_terminate():
    eq = equation('when x > 1 then reinit(v, -v); k = pre(k) + 1; elsewhen initial() then terminate("bye"); end when;')
    (c1, body1), (c2, body2) = eq.branches
    assert c1 == ast.BinaryOp(">", ref("x"), num(1))
    assert body1[0] == ast.CallEquation(ast.Call(ref("reinit"), (ref("v"), ast.UnaryOp("-", ref("v")))))
    assert c2 == ast.Call(ref("initial"))
    assert body2[0].call.args == (ast.String("bye"),)


def test_assert_with_named_argument():
    eq = equation('assert(x > 0, "x must be positive", level = AssertionLevel.warning);')
    assert eq.call.func == ref("assert") and eq.call.named_args[0].name == "level"


def test_initial_equation_section():
    (init, normal) = model("initial equation x = 0; equation der(x) = 1;").body.equations
    assert init.initial and not normal.initial


def test_initial_as_a_name_in_equations():
    eq = equation("y = if initial() then 0 else 1;")
    assert eq.rhs.branches[0][0] == ast.Call(ref("initial"))


# ---------------------------------------------------------------- statements (functions)


def test_assignment_and_multiple_assignment():
    assert statement("y := x + 1;") == ast.Assignment((ref("y"),), ast.BinaryOp("+", ref("x"), num(1)))
    multi = statement("(a, , b) := f(x);")
    assert multi.targets == (ref("a"), None, ref("b")) and multi.value == ast.Call(ref("f"), (ref("x"),))


def test_if_for_while_return_break_statements():
    st = statement("for i in 1:n loop while x > 0 loop x := x - 1; if x < 1 then break; "
                   "elseif x > 5 then return; else x := 0; end if; end while; end for;")
    (loop,) = st.body
    assert isinstance(loop, ast.WhileStatement)
    cond = loop.body[1]
    assert isinstance(cond, ast.IfStatement)
    assert cond.branches[0][1] == (ast.Break(),) and cond.branches[1][1] == (ast.Return(),)


def test_when_statement_and_call_statement():
    st = statement('when x > 1 then y := 2; elsewhen x < 0 then assert(false, "no"); end when;')
    assert len(st.branches) == 2 and isinstance(st.branches[1][1][0], ast.CallStatement)


def test_initial_algorithm_section():
    (sec,) = model("initial algorithm x := 1;").body.algorithms
    assert sec.initial


# ---------------------------------------------------------------- 1.4 expressions


@pytest.mark.parametrize("text, node", [
    ("12", ast.Number(12, True)),
    ("1.5", ast.Number(1.5, False)),
    ("1e3", ast.Number(1000.0, False)),
    ("2.", ast.Number(2.0, False)),
    ("1.5E-3", ast.Number(0.0015, False)),
    ("true", ast.Boolean(True)),
    ("false", ast.Boolean(False)),
    ('"a\\"b\\n"', ast.String('a"b\n')),
    ("time", ref("time")),
    ("a.b[1, 2].c", ast.ComponentRef((ast.RefPart("a"), ast.RefPart("b", (num(1), num(2))), ast.RefPart("c")))),
    ("'quoted name'", ref("'quoted name'")),
])
def test_literals_and_references(text, node):
    assert expr(text) == node


@pytest.mark.parametrize("op", ["+", "-", "*", "/", "^", ".+", ".-", ".*", "./", ".^",
                                "==", "<>", "<", "<=", ">", ">=", "and", "or"])
def test_every_binary_operator(op):
    assert expr(f"a {op} b") == ast.BinaryOp(op, ref("a"), ref("b"))


def test_unary_operators():
    assert expr("not a") == ast.UnaryOp("not", ref("a"))
    assert expr("-a") == ast.UnaryOp("-", ref("a"))
    assert expr("+a") == ast.UnaryOp("+", ref("a"))


def test_if_expression_with_elseif():
    assert expr("if a then 1 elseif b then 2 else 3") == ast.IfExpr(((ref("a"), num(1)), (ref("b"), num(2))), num(3))


def test_array_constructor_matrix_and_nesting():
    assert expr("{1, {2, 3}}") == ast.ArrayConstructor((num(1), ast.ArrayConstructor((num(2), num(3)))))
    assert expr("[1; 2]") == ast.Matrix(((num(1),), (num(2),)))
    assert expr("[a, b]") == ast.Matrix(((ref("a"), ref("b")),))


def test_ranges_two_and_three_parts():
    assert expr("1:n") == ast.Range(num(1), ref("n"))
    assert expr("0:0.5:2") == ast.Range(num(0), num(2), ast.Number(0.5, False))


def test_end_and_colon_in_subscripts():
    assert expr("x[end]") == ref("x", ast.End())
    assert expr("x[end - 1, :]") == ref("x", ast.BinaryOp("-", ast.End(), num(1)), ast.Colon())
    assert expr("x[2:end]") == ref("x", ast.Range(num(2), ast.End()))
    assert expr("x[{1, end}]") == ref("x", ast.ArrayConstructor((num(1), ast.End())))


BUILTINS = ("der pre edge change initial terminal sample noEvent smooth homotopy abs sign sqrt min max mod "
            "rem div floor ceil integer sin cos tan asin acos atan atan2 sinh cosh tanh exp log log10 sum "
            "product size ndims ones zeros fill identity transpose cross linspace scalar vector").split()


@pytest.mark.parametrize("name", BUILTINS)
def test_builtins_are_ordinary_calls(name):
    assert expr(f"{name}(a, 2)") == ast.Call(ref(name), (ref("a"), num(2)))


def test_user_function_call_with_named_args_and_dotted_name():
    assert expr("Lib.f(1, k = 2)") == ast.Call(ref("Lib.f"), (num(1),), (ast.NamedArg("k", num(2)),))
    assert expr("f()") == ast.Call(ref("f"))


# ---------------------------------------------------------------- spans


def test_every_node_has_a_span_pointing_at_its_text():
    text = "model M\n  Real x(start = 1);\nequation\n  der(x) = -2 * x;\nend M;\n"
    (cls,) = parse(text, "spans.mph").classes
    eq = cls.body.equations[0].equations[0]
    assert (eq.span.file, eq.span.line, eq.span.col) == ("spans.mph", 4, 3)
    assert (eq.rhs.span.line, eq.rhs.span.col, eq.rhs.span.end_col) == (4, 12, 18)
    assert eq.lhs.span.col == 3 and eq.lhs.span.end_col == 9
    comp = cls.body.elements[0]
    assert (comp.span.line, comp.span.col) == (2, 8)
    assert cls.span.line == 1 and cls.span.end_line == 5


def _walk(node):
    yield node
    for value in vars(node).values():
        for item in (value if isinstance(value, tuple) else (value,)):
            for sub in (item if isinstance(item, tuple) else (item,)):
                if isinstance(sub, ast.Node):
                    yield from _walk(sub)


def test_no_node_of_the_constructs_file_lacks_a_span():
    from pathlib import Path
    path = Path(__file__).with_name("data") / "constructs.mph"
    from mphlang.lang.parser import parse_file
    missing = [type(n).__name__ for n in _walk(parse_file(path)) if n.span is None]
    assert missing == []


def test_empty_class_and_bare_declaration_have_spans():
    (cls,) = parse("model M end M;\nmodel N Real x; end N;\n").classes[:1]
    assert cls.body.span is not None
    prefix = parse("model N Real x; end N;").classes[0].body.elements[0].prefix
    assert (prefix.span.col, prefix.span.end_col) == (9, 9)
