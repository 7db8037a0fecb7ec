"""A construct outside the subset refuses only the classes a model uses (issue 17, item 7).

The parser attaches each EP014 error to the class it is written in; the compiler reports it when
that class is used (as the model, a component type, a base class, a function, a short-class
base), with a note at the use. A file holding such a class next to the model is not refused.
"""

from __future__ import annotations

import pytest

from mphlang.compiler.flatten import flatten
from mphlang.lang.diagnostics import CompileError
from mphlang.lang.parser import parse

LIBRARY = """package P
  type Color = enumeration(:);
  operator record Bus
    Real x;
  end Bus;
  function external_f
    input Real u;
    output Real y;
  external "C" y = f(u);
  end external_f;
  model Decay
    Real x(start = 1, fixed = true);
  equation
    der(x) = -x;
  end Decay;
end P;
"""


def flatten_p(extra: str, model: str):
    return flatten(parse(LIBRARY + extra, "P.mo"), model)


def test_unused_classes_with_unsupported_constructs_do_not_refuse_the_file():
    assert flatten_p("", "P.Decay").name == "P.Decay"


@pytest.mark.parametrize("use, line, word", [
    ("model M\n  P.Bus w;\nend M;\n", 3, "operator"),
    ("model M\n  connector C\n    extends P.Bus;\n  end C;\n  C c;\nend M;\n", 3, "operator"),
    ("model M\n  P.Color c;\nend M;\n", 2, "enumeration(:)"),
    ("model M\n  Real y = P.external_f(time);\nend M;\n", 9, "external"),
])
def test_a_used_class_reports_its_unsupported_construct_with_the_use(use, line, word):
    with pytest.raises(CompileError) as info:
        flatten_p(use, "M")
    unsupported = [d for d in info.value.diagnostics if d.code == "EP014"]
    assert unsupported and {d.span.line for d in unsupported} == {line}, str(info.value)
    assert word in unsupported[0].message
    assert any(n.span is not None and n.span.line > LIBRARY.count("\n") for n in unsupported[0].notes)


def test_the_model_itself_reports_its_unsupported_construct():
    with pytest.raises(CompileError) as info:
        flatten_p("", "P.Bus")
    assert ("EP014", 3) in [(d.code, d.span.line) for d in info.value.diagnostics]
