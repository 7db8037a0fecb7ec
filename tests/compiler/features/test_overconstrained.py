"""Overdetermined connectors (MLS 9.4): a loop of reference angles through two parallel lines is
broken at one connect, the root is the source's angle, and the electrical part is connected as
usual: the load current is V/(R1 R2/(R1 + R2) + RL)."""

from __future__ import annotations

import numpy as np
import pytest

import mphlang
from features_support import MODELS, refused, simulate


@pytest.fixture(scope="module")
def network():
    return simulate("Overconstrained", "Network")


def test_the_network_carries_the_root_angle_and_the_parallel_current(network):
    t = np.asarray(network.t)
    for name in ("source.p.theta", "line1.b.theta", "line2.b.theta", "load.p.theta"):
        np.testing.assert_allclose(network[name], 314.159 * t, rtol=1e-12, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(network["load.p.i"], 10 / (2 * 3 / 5 + 5), rtol=1e-12)
    np.testing.assert_allclose(network["line1.a.i"] / network["line2.a.i"], 1.5, rtol=1e-12)


def test_the_root_is_the_source_angle(network):
    assert network["source.reference"][-1] == 1 and network["load.reference"][-1] == 0


def test_one_connect_of_the_loop_is_broken():
    flat = mphlang.load(MODELS / "Overconstrained.mph", "Overconstrained.Network").flat
    equated = [e for e in flat.equations if e.origin.kind.name == "CONNECTION" and "theta" in e.equation_text()]
    assert len(equated) == 3  # four connects, one loop: one connect left out of the spanning tree


HEADER = """model M
  type A
    extends Real;
    function equalityConstraint
      input A a;
      input A b;
      output Real residue[0];
    algorithm
    end equalityConstraint;
  end A;
  connector C
    A theta;
    Real v;
    flow Real i;
  end C;
  model Two
    C c1;
    C c2;
  end Two;
  Two m;
equation
  m.c1.v = 1;
  m.c1.i = 1;
  m.c1.theta = 0;
"""


@pytest.mark.parametrize("statements, line, code, fragment", [
    ("  Connections.root(m.c1.theta);\n  Connections.root(m.c2.theta);\n  connect(m.c1, m.c2);\n", 26, "EF024",
     "are both `Connections.root` of one connected set"),
    ("  Connections.branch(m.c1.theta, m.c2.theta);\n  Connections.branch(m.c2.theta, m.c1.theta);\n", 26, "EF024",
     "closes a loop of branches"),
    ("  Connections.root(m.c1.v);\n", 25, "EF105", "`m.c1.v` is not an overdetermined type or record"),
])
def test_graph_rules_are_located(tmp_path, statements, line, code, fragment):
    refused(tmp_path / "M.mph", HEADER + statements + "end M;\n", line, code, fragment)
