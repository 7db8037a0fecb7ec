"""The history buffer behind `delay(expr, d[, dmax])` (MLS 3.7.4.1), numpy only.

delay(e, d) is e(time - d) for time > t0 + d and e(t0) before (the start value
of the expression at the start time). The generated code computes the current
values of every delayed expression (`DAESystem.delay_values`); the integration
loop records them with their time after every accepted step, after the
consistent initialization and after every event (`record`), and a residual
evaluation reads e(time - d) from the record by cubic interpolation (`value`).

An event makes e jump; both sides are recorded at the event time, so a query
just before it reads the left values and one just after the right values. The
solver's steps are limited to the smallest constant delay (`step_limit`), so a
query time t - d lies in the recorded past; a variable delay shorter than the
current step falls between the last record and the current point, and is
interpolated between them (the current value of e is passed along).
Records older than the largest `dmax` are dropped.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

PRUNE_EVERY = 512  # records between two prunings of the entries older than the largest dmax
SUBSTEPS = 4  # points of each accepted step's dense output recorded


class DelayBuffer:
    """Recorded (t, values of the delayed expressions), in time order."""

    def __init__(self, count: int) -> None:
        self.count = count
        self.horizon = math.inf
        """How far back a query can reach: the largest dmax (or delay) of the model."""
        self.times: list[float] = []
        self.values: list[np.ndarray] = []
        self._since_prune = 0

    def reset(self, horizon: float = math.inf) -> None:
        """Forget the history (a new simulation run) that will reach back `horizon` at most."""
        self.times, self.values, self._since_prune = [], [], 0
        self.horizon = horizon

    def adopt(self, other: DelayBuffer) -> None:
        """Continue the history of `other` (the system after a state reselection reads the same past)."""
        self.times, self.values = other.times, other.values

    def record(self, t: float, values) -> None:
        """Append the values at time t (a second record at the same time is the right limit of an event)."""
        if self.times and t < self.times[-1]:
            return  # a step redone from an earlier time: the later records are from the discarded try
        self.times.append(float(t))
        self.values.append(np.array(values, dtype=float))
        self._since_prune += 1
        if self._since_prune >= PRUNE_EVERY:
            self._prune()

    def _prune(self) -> None:
        self._since_prune = 0
        if not math.isfinite(self.horizon):
            return
        cutoff = self.times[-1] - 2.0 * self.horizon
        keep = bisect.bisect_left(self.times, cutoff)
        if keep > 1:
            del self.times[:keep - 1]
            del self.values[:keep - 1]

    def value(self, k: int, t: float, d: float, current: float) -> float:
        """delay(e_k, d) at time t; `current` is e_k now (used before anything is recorded and for
        a query between the last record and t)."""
        if not self.times:
            return current  # the initialization: time - d <= t0, e(t0) is e now
        k, at = int(k), t - max(float(d), 0.0)
        times = self.times
        if at <= times[0]:
            return float(self.values[0][k])
        last = times[-1]
        if at >= last:
            if t <= last or math.isclose(t, last):
                return float(self.values[-1][k])
            weight = (at - last) / (t - last)
            return float((1.0 - weight) * self.values[-1][k] + weight * current)
        right = bisect.bisect_right(times, at)  # times[right - 1] <= at < times[right]
        return self._interpolate(k, at, right)

    def _interpolate(self, k: int, at: float, right: int) -> float:
        """Cubic Lagrange interpolation on the (up to) four records around `at`, none across an event
        (two records at one time): error O(h^4) on a smooth stretch instead of linear's O(h^2)."""
        times = self.times
        if _same_instant(times[right - 1], times[right]):
            return float(self.values[right][k])  # between the two sides of an event: its right limit
        lo, hi = right - 1, right
        for _ in range(2):  # up to four nodes, two on each side when the stretch allows, else one side more
            if hi - lo < 3 and lo > 0 and not _same_instant(times[lo - 1], times[lo]):
                lo -= 1
            if hi - lo < 3 and hi + 1 < len(times) and not _same_instant(times[hi], times[hi + 1]):
                hi += 1
        while hi - lo < 3 and lo > 0 and not _same_instant(times[lo - 1], times[lo]):
            lo -= 1
        nodes = range(lo, hi + 1)
        total = 0.0
        for i in nodes:
            weight = 1.0
            for j in nodes:
                if j != i:
                    weight *= (at - times[j]) / (times[i] - times[j])
            total += weight * float(self.values[i][k])
        return total


def _same_instant(a: float, b: float) -> bool:
    """Two records of one event (a time event's left side is recorded an ulp before it)."""
    return b - a <= 1e-12 * max(1.0, abs(b))


def start(system, p) -> float:
    """Empty the history of `system` for a new run; the largest solver step that keeps every constant
    delay's query in the recorded past (inf without delays)."""
    if getattr(system, "delays", None) is None or system.delay_limit is None:
        return math.inf
    smallest, largest = (float(v) for v in system.delay_limit(np.asarray(p, dtype=float)))
    system.delays.reset(largest)
    return smallest if smallest > 0 else math.inf


def record(system, t, y, yp, p, u) -> None:
    """Record the delayed expressions of `system` at a point of the solution (no-op without delays)."""
    buffer = getattr(system, "delays", None)
    if buffer is not None and system.delay_values is not None:
        buffer.record(t, system.delay_values(t, y, yp, p, u))


def record_step(system, dense, t_old: float, t_end: float, p, u) -> None:
    """Record an accepted step at SUBSTEPS points of its dense output up to t_end (the step end or
    an event in it): the interpolation of the delays then sees the solver's accuracy inside long steps."""
    if getattr(system, "delays", None) is None or system.delay_values is None:
        return
    for j in range(1, SUBSTEPS + 1):
        t = t_old + (t_end - t_old) * j / SUBSTEPS
        y, yp = dense(t)
        system.delays.record(t, system.delay_values(t, y, yp, p, u(t)))
