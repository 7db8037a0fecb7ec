"""`NoUnknowns`: the "solver" of a system whose unknowns were all computed in closed form.

After the compiler substitutes every explicitly solvable algebraic variable,
a model without states (a resistor network driven by sources, a block
diagram without integrators) has no unknowns left: its outputs are functions
of t, p and u. Integration is then only a walk through time that still has
to stop at time events and zero crossings of its indicators (the relations
of a source's `if time < startTime`, a `when` clause), so the event loop of
`runtime.loop.Run` drives it like any solver. Steps are at most
`MAX_FRACTION` of the interval, so a sign change of an indicator of time
alone (sin(w*t) > 0) is not stepped over.
"""

from __future__ import annotations

import numpy as np

from .base import DaeSolver, DenseOutput

MAX_FRACTION = 1e-2
"""Largest step as a fraction of the integration interval."""


class NoUnknowns(DaeSolver):
    """Steps through time for a system with n = 0 (see module docstring)."""

    def __init__(self, system, t0, y0, yp0, t_bound, **options):
        super().__init__(system, t0, y0, yp0, t_bound, **options)
        self.h = MAX_FRACTION * (self.t_bound - self.t)

    def _step_impl(self) -> tuple[bool, str | None]:
        self.t = self.t + self.clip_step(self.h)
        return True, None

    def _dense_output_impl(self) -> DenseOutput:
        return _Empty(self.t_old, self.t)

    def _reset_impl(self) -> None:
        return None


class _Empty(DenseOutput):
    def _call_impl(self, t: np.ndarray):
        shape = (0,) + t.shape
        return np.zeros(shape), np.zeros(shape)
