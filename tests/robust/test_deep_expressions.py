"""Inlined functions whose nested calls multiply depth or size (EI014), and other causes the fuzzer found."""

from __future__ import annotations

import numpy as np
import pytest

import mphlang
from mphlang.lang.diagnostics import CompileError


def doubling(tmp_path, body: str, levels: int):
    """A file where f_k(u) = f_{k-1}(f_{k-1}(u)) and f_0(u) = body: depth and size grow as 2^k."""
    functions = [f"function f0 input Real u; output Real v; algorithm v := {body}; end f0;"]
    functions += [f"function f{k} input Real u; output Real v; algorithm v := f{k - 1}(f{k - 1}(u)); end f{k};"
                  for k in range(1, levels + 1)]
    path = tmp_path / "Doubling.mph"
    path.write_text("\n".join(functions + ["model Doubling", "  Real x(start = 1, fixed = true);", "equation",
                                           f"  der(x) = -f{levels}(x);", "end Doubling;", ""]))
    return path


def test_128_nested_calls_compile_and_simulate(tmp_path):
    result = mphlang.load(doubling(tmp_path, "0.01*u", 7), "Doubling").simulate(stop=1.0)
    assert result.status == "success"
    # der(x) = -(0.01^128) x: x stays 1 to machine precision
    assert np.allclose(result["x"], 1.0, rtol=1e-12)


@pytest.mark.parametrize("body, levels, message", [
    ("sin(u)", 8, "is nested more than 150 levels deep"),
    ("0.5*(1 + u)^2/(2 - sin(u))", 6, "is more than 200,000 terms large"),
])
def test_too_deep_or_too_large_is_located(tmp_path, body, levels, message):
    path = doubling(tmp_path, body, levels)
    with pytest.raises(CompileError) as caught:
        mphlang.load(path, "Doubling").check()
    text = str(caught.value)
    assert f"{path}:2:57: error[EI014]" in text and message in text


def test_string_bound_to_a_number_is_located(tmp_path):
    """Found by the fuzzer (case 1417): `Real a[n] = "An array"` ended in a TypeError."""
    path = tmp_path / "S.mph"
    path.write_text('model S\n  Real a[3] = "An array";\n  parameter Real p = "x";\n  String s = "free";\n'
                    '  parameter String f = "ok";\nequation\n  der(a) = ones(3);\nend S;\n')
    with pytest.raises(CompileError) as caught:
        mphlang.load(path).check()
    text = str(caught.value)
    assert f'{path}:2:15: error[EF101]: `a` is a Real, but it is bound to the string "An array"' in text
    assert text.count("`a` is a Real") == 1  # once per declaration, not per element
    assert f'{path}:3:22: error[EF101]: `p` is a Real, but it is bound to the string "x"' in text
    assert f"{path}:4:10: error[EF101]: the String `s` must be a parameter or a constant" in text
    assert "`f`" not in text
