"""inner/outer (MLS 5.4): an `outer` component is the `inner` one of the nearest enclosing instance;
checked against the closed form of a falling body with linear drag, v = (m g / d)(1 - exp(-d t / m))."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

import mphlang
from features_support import refused

MODEL = Path(__file__).parent / "models" / "InnerOuter.mph"


def falling(t, m, g, d):
    return g * t if d == 0 else m * g / d * (1 - np.exp(-d * t / m))


@pytest.fixture(scope="module")
def drop():
    return mphlang.load(MODEL, "InnerOuter.Drop").simulate()


@pytest.mark.parametrize("name, m, g, d", [
    ("b1.v", 1, 9.81, 0.5), ("b2.v", 2, 9.81, 0.5), ("moon.moonRock.v", 1, 1.62, 0.0),
])
def test_each_body_falls_in_its_nearest_world(drop, name, m, g, d):
    assert drop.status == "success"
    t = np.asarray(drop.t)
    np.testing.assert_allclose(drop[name], falling(t, m, g, d), rtol=1e-5, atol=1e-8)


def test_an_outer_component_adds_no_variables(drop):
    assert not any(n.startswith(("b1.world", "b2.world", "moon.moonRock.world")) for n in drop.trajectory_names)
    assert drop["world.g"][0] == 9.81 and drop["moon.world.g"][0] == 1.62


def test_an_inner_outer_component_serves_below_what_it_makes_of_the_one_above():
    result = mphlang.load(MODEL, "InnerOuter.Nested").simulate()
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["half.body.v"], falling(t, 1, 4.905, 0.5), rtol=1e-5, atol=1e-8)
    assert result["half.world.g"][0] == 4.905 and result["world.g"][0] == 9.81  # the inner part, the outer


def test_a_missing_inner_is_made_at_the_top_level_with_a_warning(caplog):
    model = mphlang.load(MODEL, "InnerOuter.Alone")
    with caplog.at_level(logging.WARNING):
        assert "world.g" in model.flat.variables  # flattened here even when the compiled code is cached
    assert "no `inner world` encloses `body.world`" in caplog.text
    result = model.simulate()
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["body.v"], falling(t, 1, 9.81, 0.5), rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("outer, fragment", [
    ("outer World world(g = 3);", "the outer component `world` cannot be modified"),
    ("outer Real world;", "it is a Real, the inner one of class `M.World`"),
    ("outer Other world;", "`M.World` is no subtype of `M.Other`"),
])
def test_an_outer_that_cannot_be_its_inner_is_located(tmp_path, outer, fragment):
    refused(tmp_path / "M.mph", "model M\n  model World\n    parameter Real g = 1;\n  end World;\n  model Other\n"
            "    parameter Real h = 1;\n  end Other;\n  model Part\n"
            f"    {outer}\n  end Part;\n  inner World world;\n  Part part;\nend M;\n", 9, "EI031", fragment)
