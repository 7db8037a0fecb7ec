"""The semi-active damper (models/hydraulic/SemiActiveDamper.mph) measured like a damper maker does.

The rig strokes the rod sinusoidally at 3 Hz; a stroke of peak velocity v_peak gives one
rebound and one compression peak force (the VDA-style peak-force-velocity curve) and a
force-velocity loop. The properties asserted are those of measured semi-active damper
curves: no force at rest; the force-velocity family monotone in valve current (more current,
more force at every velocity) and in velocity (for each current, more force the faster the
rod moves); rebound stronger than compression; a few kN at 1 m/s.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from library_support import SKIP_REASON, pipeline_available, series, simulate_example, times

pytestmark = pytest.mark.skipif(not pipeline_available(), reason=SKIP_REASON)

MODEL = "hydraulic/SemiActiveDamper.mph"
PERIOD = 1 / 3
CURRENTS = (0.3, 0.9, 1.6)
PEAK_VELOCITIES = (0.05, 0.2, 1.0)
LEVELS = np.linspace(0.05, 0.95, 19)
"""Velocities along a stroke, as fractions of its peak velocity, where the loop is compared.
From 5 %: just after a reversal the chambers' compressibility lag (the at-rest force of
test_no_force_at_zero_velocity) still dominates the few newtons of a soft valve."""


@functools.lru_cache(maxsize=None)
def _last_cycle(current: float, v_peak: float):
    """(velocity, damping force) over the second stroke period, after the start transient."""
    r = simulate_example(MODEL, stop=2 * PERIOD, params={"I": current, "v_peak": v_peak}, rtol=1e-6)
    last = times(r) >= PERIOD
    return series(r, "v")[last], series(r, "f_damping")[last]


def _peaks(current: float, v_peak: float) -> tuple[float, float]:
    """(rebound peak force, compression peak force) of one stroke."""
    _, force = _last_cycle(current, v_peak)
    return float(force.max()), float(force.min())


@pytest.mark.parametrize("v_peak", PEAK_VELOCITIES)
def test_no_force_at_zero_velocity(v_peak):
    for current in CURRENTS:
        velocity, force = _last_cycle(current, v_peak)
        i = np.where(np.diff(np.sign(velocity)) != 0)[0]
        assert len(i) >= 2
        # The force at the stroke ends, interpolated to v = 0: only the compressibility lag of
        # the chambers is left there, under 3 % of the peak force even in the 1 m/s stroke.
        at_rest = force[i] + (force[i + 1] - force[i]) * (0 - velocity[i]) / (velocity[i + 1] - velocity[i])
        assert np.abs(at_rest).max() < 0.03 * np.abs(force).max()


def test_force_has_the_sign_of_velocity():
    for current in CURRENTS:
        velocity, force = _last_cycle(current, 1.0)
        moving = np.abs(velocity) > 0.1
        assert np.all(np.sign(force[moving]) == np.sign(velocity[moving]))


def _branches(current: float, v_peak: float) -> np.ndarray:
    """The loop's force at |v| = LEVELS*v_peak on each quarter stroke, shape (4, len(LEVELS)).

    Rows: rebound speeding up, rebound slowing down, compression speeding up, compression
    slowing down; a quarter stroke is monotone in |v|, so the force is interpolated on it.
    """
    velocity, force = _last_cycle(current, v_peak)
    speeding_up = np.gradient(np.abs(velocity)) > 0
    rows = []
    for direction in (velocity > 0, velocity < 0):
        for phase in (speeding_up, ~speeding_up):
            quarter = direction & phase
            order = np.argsort(np.abs(velocity[quarter]))
            rows.append(np.interp(LEVELS * v_peak, np.abs(velocity[quarter])[order], force[quarter][order]))
    return np.array(rows)


def _strictly_increasing(values: np.ndarray, axis: int) -> bool:
    return bool(np.all(np.diff(values, axis=axis) > 0))


@pytest.mark.parametrize("v_peak", PEAK_VELOCITIES)
def test_more_current_more_force_at_every_velocity(v_peak):
    # The peak forces of the stroke, and the force at every velocity of its loop, on all four
    # quarter strokes: the magnitude grows with the current (axis 0 of `loops`).
    rebound, compression = zip(*(_peaks(current, v_peak) for current in CURRENTS))
    assert all(b > a for a, b in zip(rebound, rebound[1:])), rebound
    assert all(b < a for a, b in zip(compression, compression[1:])), compression
    loops = np.array([_branches(current, v_peak) for current in CURRENTS])
    assert _strictly_increasing(np.abs(loops), axis=0), np.round(loops)


@pytest.mark.parametrize("current", CURRENTS)
def test_more_velocity_more_force_for_every_current(current):
    # Along each quarter stroke the force grows with the rattle velocity: rebound force up
    # with v > 0, compression force down (more negative) with v < 0, i.e. F increasing in v.
    for v_peak in PEAK_VELOCITIES:
        loop = _branches(current, v_peak)
        assert _strictly_increasing(np.abs(loop), axis=1), (v_peak, np.round(loop))
        assert np.all(loop[:2] > 0) and np.all(loop[2:] < 0), (v_peak, np.round(loop))
    # And across strokes: the peak-force-velocity curve rises in rebound and falls in compression.
    rebound, compression = zip(*(_peaks(current, v_peak) for v_peak in PEAK_VELOCITIES))
    assert all(b > a for a, b in zip(rebound, rebound[1:])), rebound
    assert all(b < a for a, b in zip(compression, compression[1:])), compression


def test_rebound_stronger_than_compression_and_a_few_kilonewtons():
    for current in CURRENTS:
        rebound, compression = _peaks(current, 1.0)
        assert 0.5e3 < rebound < 5e3 and 0.3e3 < -compression < 3e3
        assert rebound > 1.2 * -compression  # asymmetric, as car dampers are
    hard_rebound, _ = _peaks(CURRENTS[-1], 1.0)
    soft_rebound, _ = _peaks(CURRENTS[0], 1.0)
    assert hard_rebound > 2 * soft_rebound  # the valve spans a useful range


def test_damper_curves_script_writes_its_plot_without_a_display(tmp_path, monkeypatch, capsys):
    # models/hydraulic/damper_curves.py with one current and one stroke: no display, no -o,
    # so the figure goes to damper_curves.png in the working folder, and the script says so.
    import importlib.util

    from library_support import MODELS

    spec = importlib.util.spec_from_file_location("damper_curves", MODELS / "hydraulic" / "damper_curves.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    script.main(["--currents", "1.6", "--peak-velocities", "1.0"])
    written = tmp_path / "damper_curves.png"
    assert f"wrote {written}" in capsys.readouterr().out
    assert written.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and written.stat().st_size > 20_000
