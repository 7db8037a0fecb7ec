"""Expandable connectors (MLS 9.1.3): a control bus whose members come from the connects, alone and
across buses joined to each other, checked against the closed loop x = exp(-2 t)."""

from __future__ import annotations

import numpy as np
import pytest

from features_support import refused, simulate


@pytest.mark.parametrize("model, prefix", [("Loop", ""), ("Distributed", "sensing.")])
def test_the_bus_closes_the_loop(model, prefix):
    result = simulate("Buses", model)
    t = np.asarray(result.t)
    np.testing.assert_allclose(result[f"{prefix}plant.x"], np.exp(-2 * t), rtol=1e-5, atol=1e-8)
    np.testing.assert_allclose(result["bus.force"], -2 * np.exp(-2 * t), rtol=1e-5, atol=1e-8)


BUS = "model M\n  expandable connector EC\n    Real declared;\n  end EC;\n  connector Out = output Real;\n"


@pytest.mark.parametrize("text, line, code, fragment", [
    (BUS + "  Out o = time;\n  EC ec;\n  Real y = ec.declared;\nequation\n  connect(o, ec.other);\nend M;\n", 8, "EF025",
     "`ec.declared` is a member of an expandable connector that no connect makes present"),
    (BUS + "  EC ec1, ec2;\nequation\n  connect(ec1.a, ec2.a);\nend M;\n", 8, "EF002",
     "two undeclared members of expandable connectors"),
    (BUS + "  Out o = time;\n  EC ec(declared = 1);\nequation\n  connect(o, ec.declared);\nend M;\n", 7, "EF002",
     "cannot be modified"),
])
def test_bus_rules_are_located(tmp_path, text, line, code, fragment):
    refused(tmp_path / "M.mph", text, line, code, fragment)
