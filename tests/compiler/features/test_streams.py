"""Stream connectors (MLS 15): the flow-weighted mixing of inStream at a three-member set, and across
the outside connectors of a pass-through pipe, checked against the closed form of a mixing volume,
h = h_mix + (h0 - h_mix) exp(-m t / M)."""

from __future__ import annotations

import numpy as np
import pytest

from features_support import refused, simulate


@pytest.mark.parametrize("model", ["Mixing", "Piped"])
def test_the_mixing_volume_approaches_the_mixed_inflow(model):
    result = simulate("Streams", model)
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["mixed"], 300.0, rtol=1e-9)
    np.testing.assert_allclose(result["volume.h"], 300 - 200 * np.exp(-3 * t / 10), rtol=1e-6)


def test_the_pipe_passes_each_side_what_the_other_brings():
    result = simulate("Streams", "Piped")
    np.testing.assert_allclose(result["pipe.port_b.h_outflow"], 300.0, rtol=1e-9)  # into the volume
    np.testing.assert_allclose(result["pipe.port_a.h_outflow"], result["volume.h"], rtol=1e-9)  # back upstream


@pytest.mark.parametrize("text, line, code, fragment", [
    ("model M\n  connector C\n    flow Real f;\n    Real e;\n  end C;\n  C c;\n  Real i = inStream(c.e);\nend M;\n",
     7, "EF105", "`inStream` takes a stream variable of a connector"),
    ("model M\n  stream Real s;\nend M;\n", 2, "EI026", "`stream` applies only in a connector"),
    ("model M\n  connector C\n    Real e;\n    stream Real s;\n  end C;\n  C c;\nend M;\n", 2, "EI021",
     "a stream connector has exactly one scalar flow variable"),
])
def test_stream_rules_are_located(tmp_path, text, line, code, fragment):
    refused(tmp_path / "M.mph", text, line, code, fragment)
