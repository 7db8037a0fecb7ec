"""delay, sample and String() (MLS 3.7), end to end against closed forms.

The delay history (runtime/delay.py) is also checked on its own: cubic interpolation within a
smooth stretch, the right limit at an event, e(t0) before any history.
"""

from __future__ import annotations

import numpy as np
import pytest
from features_support import MODELS, simulate

import mphlang
from mphlang.runtime.delay import DelayBuffer


def test_delays_match_the_method_of_steps():
    result = simulate("Builtins", "Delays")
    t = result.t
    assert result["x"] == pytest.approx(np.where(t <= 1, 1 - t, t * t / 2 - 2 * t + 1.5), abs=1e-8)
    assert result["y"] == pytest.approx(np.where(t <= 0.5, 0, np.sin(t - 0.5)), abs=1e-5)
    assert result["z"] == pytest.approx(np.maximum(0.9 * t - 0.2, 0), abs=1e-9)  # a varying delay


def test_sample_in_equations_and_in_vector_conditions():
    result = simulate("Builtins", "Samples")
    t = result.t
    off = np.abs(t * 8 - np.round(t * 8)) > 1e-6  # off the sample instants
    ticks = np.maximum(np.floor((t - 0.125) / 0.25) + 1, 0)
    assert result["n"][off] == pytest.approx(ticks[off])
    expected_m = (t >= 0.1).astype(float) + (t >= 0.6) + (t >= 0.75)
    away = (np.abs(t - 0.1) > 1e-6) & (np.abs(t - 0.6) > 1e-6) & (np.abs(t - 0.75) > 1e-6)
    assert result["m"][away] == pytest.approx(expected_m[away])


def test_string_formats_the_values_of_a_failing_assert():
    result = mphlang.load(MODELS / "Builtins.mph", "Builtins.Messages").simulate()
    assert result.status == "failed"
    assert result.t_reached == pytest.approx(np.log(2), abs=1e-6)
    assert "x = 0.5 fell below 0.5 at t = 0.693147" in result.message


def test_the_history_interpolates_cubically_and_keeps_both_sides_of_an_event():
    buffer = DelayBuffer(1)
    assert buffer.value(0, 0.0, 1.0, 7.0) == 7.0  # nothing recorded: e(t0) is e now
    for t in np.linspace(0, 1, 11):
        buffer.record(t, [t ** 3])
    assert buffer.value(0, 1.0, 0.45, 0.0) == pytest.approx(0.55 ** 3, abs=1e-12)  # exact for cubics
    buffer.record(1.0, [10.0])  # an event at t = 1: the right limit
    assert buffer.value(0, 1.2, 0.2, 10.0) == 10.0
    assert buffer.value(0, 1.2, 0.25, 10.0) == pytest.approx(0.95 ** 3, abs=1e-12)
    assert buffer.value(0, 0.5, 2.0, 0.0) == 0.0  # before the start: e(t0)
