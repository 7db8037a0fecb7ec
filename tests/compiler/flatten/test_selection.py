"""Which class `mph` simulates: `-m NAME`, else the default model of the file (compiler/selection.py)."""

from __future__ import annotations

import pytest

from mphlang import cli
from mphlang.compiler.flatten import flatten
from mphlang.lang.diagnostics import CompileError
from mphlang.lang.parser import parse

GAIN = "block Gain\n  input Real u;\n  output Real y;\nequation\n  y = 2*u;\nend Gain;\n"


@pytest.mark.parametrize("text, chosen", [
    ("class Test\n  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;\nend Test;\n", "Test"),
    (GAIN, "Gain"),
    (GAIN + "class Bench\n  Gain g;\nequation\n  g.u = time;\nend Bench;\n", "Bench"),
    (GAIN + "model Plant\n  Real x;\nequation\n  x = 1;\nend Plant;\n", "Plant"),
    ("package P\n  model M\n    Real x = 1;\n  end M;\n  partial model Base\n  end Base;\nend P;\n", "P.M"),
])
def test_the_default_model(text, chosen):
    assert flatten(parse(text, "T.mo")).name == chosen


def test_two_unrelated_candidates_ask_for_m():
    text = "model A\n  Real x = 1;\nend A;\nmodel B\n  Real y = 2;\nend B;\n"
    with pytest.raises(CompileError) as info:
        flatten(parse(text, "T.mo"))
    [diag] = info.value.diagnostics
    assert diag.code == "EF001" and "`A`, `B`" in diag.message and diag.span is not None


def test_m_names_a_nested_class_by_its_full_or_own_name():
    text = "package P\n  model M\n    Real x = 1;\n  end M;\n  model N\n    Real y = 1;\n  end N;\nend P;\n"
    assert flatten(parse(text, "T.mo"), "P.N").name == "P.N"
    assert flatten(parse(text, "T.mo"), "N").name == "P.N"


def test_check_without_a_file_takes_a_full_name_from_lib(tmp_path, capsys):
    (tmp_path / "Lib").mkdir()
    (tmp_path / "Lib" / "package.mo").write_text("package Lib\nend Lib;\n")
    (tmp_path / "Lib" / "Decay.mo").write_text(
        "within Lib;\nmodel Decay\n  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;\nend Decay;\n")
    assert cli.main(["check", "--lib", str(tmp_path), "-m", "Lib.Decay"]) == 0
    assert "model Lib.Decay: 1 equation" in capsys.readouterr().out
    assert cli.main(["check", str(tmp_path / "Lib")]) == 2
    assert "name the model with -m" in capsys.readouterr().err
