"""replaceable/redeclare (MLS 7.3), checked against the closed forms of an RC discharge,
v = exp(-t / (R C)), and of an LC oscillator, v = cos(t / sqrt(L C)), whose load is redeclared."""

from __future__ import annotations

import numpy as np
import pytest

import mphlang
from features_support import refused, simulate


@pytest.mark.parametrize("model, tau", [("Discharge", 1.0), ("Faster", 0.5), ("Circuit", 2.0), ("Doubled", 1.0),
                                        ("Packaged", 3.0)])
def test_a_redeclared_component_changes_the_circuit(model, tau):
    result = simulate("Redeclare", model)
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["c.v"], np.exp(-t / tau), rtol=1e-5, atol=1e-7)


def test_a_resistor_redeclared_as_an_inductor_oscillates():
    result = simulate("Redeclare", "Resonant")
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["c.v"], np.cos(t / np.sqrt(1e-3)), atol=1e-4)
    assert "load.i" in result.trajectory_names and "load.R" not in result.trajectory_names


def test_a_redeclared_class_changes_every_component_of_it():
    result = simulate("Redeclare", "Banks")
    t = np.asarray(result.t)
    for capacitor, tau in (("c1", 1.0), ("c2", 2.0), ("c3", 4.0)):
        np.testing.assert_allclose(result[f"{capacitor}.v"], np.exp(-t / tau), rtol=1e-5, atol=1e-7,
                                   err_msg=capacitor)


def test_a_medium_package_passed_down_an_instance_hierarchy():
    result = simulate("Redeclare", "Heating")
    t = np.asarray(result.t)
    for plant, rho, cp in (("water", 1000, 4184), ("oil", 870, 1900)):
        np.testing.assert_allclose(result[f"{plant}.tank.T"], 293.15 + 1000 * t / (rho * 1e-3 * cp), rtol=1e-9,
                                   err_msg=plant)
        np.testing.assert_allclose(result[f"{plant}.tank.C"], rho * 1e-3 * cp, rtol=1e-12, err_msg=plant)


def test_an_unspecified_enumeration_takes_the_redeclared_one():
    result = simulate("Redeclare", "Selected")
    assert result["k"][-1] == 2  # Speed.medium


def test_a_class_extends_without_redeclare_leaves_the_inherited_uses_alone(tmp_path):
    refused(tmp_path / "M.mph", "model M\n  model A\n    replaceable model B\n      Real x = 1;\n    end B;\n"
            "    B b;\n  end A;\n  extends A;\n  model extends B\n    Real y = 2;\n  end B;\n  Real z = b.y;\n"
            "end M;\n", 12, "EN001", "`b` has no component `y`")


@pytest.mark.parametrize("text, line, fragment", [
    ("model M\n  model A\n    model B\n      Real x = 1;\n    end B;\n  end A;\n  extends A;\n"
     "  model extends B\n    Real y = 2;\n  end B;\n  B b;\nend M;\n", 8, "`B` is not replaceable"),
    ("model M\n  replaceable model A\n    Real x = 2;\n  end A;\n  extends A;\nend M;\n", 5,
     "a base class cannot be replaceable"),
])
def test_class_extends_and_base_classes_follow_the_replaceable_rules(tmp_path, text, line, fragment):
    refused(tmp_path / "M.mph", text, line, "EI033", fragment)


LIBRARY = """model M
  model A
    Real x = 1;
  end A;
  model B
    Real x = 2;
    Real y = 3;
  end B;
  model Holder
    {declaration}
  end Holder;
  Holder h{modifier};
end M;
"""


@pytest.mark.parametrize("declaration, modifier, code, fragment", [
    ("A a;", "(redeclare B a)", "EI033", "`a` is not replaceable, so it cannot be redeclared"),
    ("replaceable B b;", "(redeclare A b)", "EI034", "no subtype of its constraining type `M.B`: it has no "
     "component `y`"),
    ("final replaceable A a;", "(redeclare B a)", "EI002", "`a` is final and cannot be redeclared"),
    ("replaceable constant Real k = 1;", "(redeclare Real k = 2)", "EI033", "`k` is a constant"),
    ("replaceable model C = B constrainedby B;\n    C c;", "(redeclare model C = A)", "EI034",
     "`M.C` is no subtype of the constraining type `M.B` of `C`"),
    ("model C = B;\n    C c;", "(redeclare model C = A)", "EI033", "`C` is not replaceable"),
])
def test_a_redeclaration_that_breaks_a_rule_is_located(tmp_path, declaration, modifier, code, fragment):
    text = LIBRARY.format(declaration=declaration, modifier=modifier)
    line = next(n for n, row in enumerate(text.splitlines(), 1) if "redeclare" in row)
    refused(tmp_path / "M.mph", text, line, code, fragment)


def test_a_redeclare_element_needs_an_inherited_element(tmp_path):
    refused(tmp_path / "M.mph", "model M\n  model A\n    Real x = 1;\n  end A;\n  model B\n    extends A;\n"
            "    redeclare Real y = 2;\n  end B;\n  B b;\nend M;\n", 7, "EI033",
            "no base class of `B` has an element `y` to redeclare")


PROTECTED = """model M
  model A
    C1 c;
  protected
    replaceable model C1
      Real x = 1;
    end C1;
  end A;
  model C2
    Real x = 2;
  end C2;
  model B
    extends A(redeclare model C1 = C2);
  end B;
  {use}
  annotation(experiment(StopTime = 1));
end M;
"""


def test_a_protected_class_is_redeclared_in_an_extends_clause(tmp_path):
    path = tmp_path / "M.mph"
    path.write_text(PROTECTED.format(use="B b;"))
    assert mphlang.load(path).simulate()["b.c.x"][-1] == 2


def test_a_protected_class_redeclared_by_a_component_modifier_is_located(tmp_path):
    refused(tmp_path / "M.mph", PROTECTED.format(use="B b(redeclare model C1 = A);"), 15, "EN006",
            "`C1` is protected and cannot be redeclared here")
