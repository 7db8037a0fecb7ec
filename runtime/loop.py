"""The integration loop: steps, output recording, events, asserts and dynamic state selection.

One `Run` drives a solver from t0 to t1. After every accepted step it

1. locates the first zero crossing of the event indicators on the step's
   dense output; time events are never crossed: the solver's `t_bound` is
   set to the next scheduled instant, so a step ends exactly there;
2. records the output grid up to the step end (or up to the event);
3. at an event, lets `events.EventHandler` apply the `when` semantics and
   restarts the solver from the consistent point after it;
4. checks the asserts (a violation stops the run with its message);
5. checks the choice of each state set (`stateselect`) and, when it
   degrades, switches to the system with a better one; the solver goes on
   with its history.

Failures end the run with status 'failed' and a message; what was recorded
before stays.
"""

from __future__ import annotations

import time

import numpy as np

from . import delay
from .base import EVENT_TOL, locate_events
from .events import EventError, EventHandler
from .faults import AssertCheck, failure_message, nonfinite_message, violation_message
from .initialization import InitializationError
from .projection import AlgebraicProjection
from .stateselect import SelectionMonitor
from .system import DAESystem

PAST_ZERO = 1e-9  # an event is handled where its indicator is past zero by this fraction of its bracket value
EVENT_CONVERGED = 1e-9  # Newton steps, in error weights, at which an event point is consistent
SUBSTEPS = 4  # parts of a step at whose ends the indicators are checked for sign changes


class Run:
    """State of one simulation run (see the module docstring)."""

    def __init__(self, make_solver, system: DAESystem, t0, t1, y0, yp0, p, u, recorder):
        self.make_solver = make_solver
        self.original = system
        self.system = system
        self.t1, self.p, self.u = t1, np.array(p, float), u
        self.recorder = recorder
        self.selection = SelectionMonitor()
        self.events: list[tuple[float, str]] = []
        self.totals: dict[str, int] = {}
        self.time_event: tuple[float, str] | None = None
        self.zero_sides: tuple[DAESystem, np.ndarray] | None = None  # see `_zero_sides`
        system, yp0 = self._start_selection(system, t0, y0, yp0)
        self.system = system
        self.solver = make_solver(system, t0, y0, yp0, self._bound(t0), self.p)
        self.handler = EventHandler(system, t0, t1, y0, yp0, self.p, u)
        self.g_old = self._indicators(t0, y0, yp0)
        self.time_events = 0
        self.t_stopped: float | None = None
        self.switched: tuple[int, float] | None = None  # (indicator, its new sign) of the last crossing
        self.refined = False  # the step with the coming crossing has been redone once
        self.deferred: tuple[float, str] | None = None  # the time event that a refined stretch stops short of
        self.refining = False  # the solver runs up to a located crossing (see `_refine`)
        self.event_seconds = 0.0
        self.projection: AlgebraicProjection | None = None  # kept while system and p stay (`_projection`)
        delay.record(system, t0, y0, yp0, self.p, u(t0))

    def _start_selection(self, system: DAESystem, t0, y0, yp0) -> tuple[DAESystem, np.ndarray]:
        """The state sets' choice checked at the consistent start point, before the first step.

        The compiler chooses at the start values, before initialization; the consistent point
        can make that choice singular (the car axis: at t = 0 the road constraint does not
        involve yl, so yl must stay a state), and no step would ever be accepted to switch
        after. A new state w gets y'[w] = y[der(w)], the value its dummy relation holds.
        """
        switched = self.selection.check(system, t0, y0, yp0, self.p, self.u(t0))
        if switched is None:
            return system, yp0
        yp0 = np.array(yp0, float)
        for state_set, dummies in zip(switched.state_sets, switched.selection):
            states = state_set.pairs[~np.asarray(dummies, bool)]
            yp0[states[:, 0]] = np.asarray(y0, float)[states[:, 1]]
        return switched, yp0

    def _bound(self, t: float) -> float:
        """The solver's t_bound: t1, or the float just before the next time event.

        Stopping one ulp short keeps every residual evaluation of the step on the
        left limit of the relations; the event itself is then handled at the exact
        instant (`self.time_event`), so a Step at 0.3 switches at 0.3 to the last bit.
        """
        self.time_event = None
        if self.system.next_time_event is None:
            return float(self.t1)
        at, label = self.system.next_time_event(t, self.p, True)
        if at > self.t1:
            return float(self.t1)
        self.time_event = (float(at), label)
        return float(max(np.nextafter(at, -np.inf), np.nextafter(t, np.inf)))

    def _indicators(self, t, y, yp, sided: bool = True):
        """The indicators at (t, y, y'), an exact zero replaced by the side its relation is on there.

        A crossing is a sign change from a nonzero value, so an indicator that starts at exactly
        0 (`x > 0` with x starting at 0) would never cross, and the relation would keep its
        value from the start however far x moved. At g = 0 a strict relation g < 0 is false and
        a non-strict one g <= 0 is true, so g takes the tiny positive or negative value that has
        the relation's value: a sign change is then exactly a change of the relation, and an
        indicator that stays at 0 (a state at rest) makes no events. (`sided=False` leaves the
        zeros, for the root finder: regula falsi stalls on a tiny value where g = 0 exactly.)
        """
        if self.system.indicators is None:
            return None
        g = np.asarray(self.system.indicators(t, y, yp, self.p, self.u(t)), float)
        if sided and g.size and not np.all(g != 0):
            zero = g == 0
            g[zero] = self._zero_sides(g.size)[zero]
        return g

    def _zero_sides(self, size: int) -> np.ndarray:
        """Per indicator: +tiny for a strict relation (false at g = 0), -tiny for a non-strict one."""
        if self.zero_sides is None or self.zero_sides[0] is not self.system or self.zero_sides[1].size != size:
            infos = self.system.event_indicators
            tiny = np.finfo(float).tiny
            sides = [-tiny if k < len(infos) and _non_strict(infos[k].description) else tiny for k in range(size)]
            self.zero_sides = (self.system, np.array(sides))
        return self.zero_sides[1]

    def stats(self) -> dict[str, int]:
        stats = dict(self.totals)
        for key, value in self.solver.stats().items():
            stats[key] = stats.get(key, 0) + value
        stats["events"] = len(self.events)
        stats["time_events"] = self.time_events
        stats["state_events"] = len(self.events) - self.time_events
        stats["state_switches"] = self.selection.switches
        return stats

    @property
    def t(self) -> float:
        """The time reached: the solver's, or the instant of a failed assert or a terminate()."""
        return self.solver.t if self.t_stopped is None else self.t_stopped

    def run(self) -> tuple[str, str]:
        """Integrate to t1: (status, message)."""
        try:
            while True:
                if self.solver.status == "finished" and self.refining:
                    outcome = self._resume(self.solver.t, self.solver.y, self.solver.yp)
                elif self.solver.status == "finished":
                    if self.time_event is None:
                        return "success", ""
                    at, label = self.time_event
                    self.time_events += 1
                    outcome = self._event(at, self.solver.y, self.solver.yp, label)
                else:
                    outcome = self._advance()
                if outcome is not None:
                    return outcome
        except (EventError, InitializationError) as exc:
            return "failed", str(exc)

    def _advance(self):
        solver = self.solver
        try:
            failure = solver.step()
        except Exception as exc:  # a model function failing in a way the solver cannot recover from
            return "failed", f"error[ER002]: simulation failed at t={solver.t:.10g}: {type(exc).__name__}: {exc}"
        if failure:
            return "failed", failure_message(self.system, solver, failure, self.p, self.u)
        fault = nonfinite_message(self.system, solver.t, solver.y, solver.yp, self.p, self.u)
        if fault is not None:  # the results end at the last good point, the step's start
            self.t_stopped = solver.t_old
            return "failed", fault
        dense = solver.dense_output()
        g_new = self._indicators(solver.t, solver.y, solver.yp)
        crossing = self._crossing(dense, g_new)
        if crossing is not None and not self.refined and solver.stats().get("steps", 0) > 1:
            # (the first step of a fresh solver is short by construction: no need to redo it)
            return self._refine(dense, crossing[0])
        t_end = solver.t if crossing is None else crossing[0]
        violated = self._violated_assert(dense, t_end)
        if violated:
            t_fail, t_good, text = violated
            self._record(dense, t_good)
            self.t_stopped = t_fail
            return "failed", text
        self._record(dense, t_end)
        delay.record_step(self.system, dense, solver.t_old, t_end, self.p, self.u)
        if crossing is not None:
            y, yp = self._consistent(dense)(t_end)
            self.switched = crossing[2]
            return self._event(t_end, y, yp, crossing[1])
        if solver.status != "finished" or solver.t >= self.t1:
            # a step that ends on a time event leaves `pre` at the values before it
            self.handler.observe(solver.t, solver.y, solver.yp, self.p)
        self.g_old = g_new
        self._check_selection()
        return None

    def _refine(self, dense, t_event: float) -> None:
        """Integrate the step with a crossing again, from its start up to the crossing.

        A long step can be accurate at its end and still have a poor
        interpolant inside (a diode turning on within it): the event state
        would be taken from that interpolant. Once per event the step is redone
        by a fresh solver, which starts small and stops at the located time;
        the crossing is then found again in a short step and handled there.
        """
        self.refined = self.refining = True
        t_old = self.solver.t_old
        y, yp = dense(t_old)
        self._accumulate_stats()
        self.deferred, self.time_event = self.time_event, None
        self.solver = self.make_solver(self.system, t_old, y, yp, t_event, self.p)
        return None

    def _resume(self, t, y, yp):
        """Continue after a refined stretch: a fresh solver towards the next bound, no event."""
        self.refining = False
        if t >= self.t1:
            return None
        deferred, self.deferred = self.deferred, None
        if deferred is not None and np.nextafter(deferred[0], -np.inf) <= t:
            self.time_events += 1  # the crossing was located on the ulp before a time event
            return self._event(deferred[0], y, yp, deferred[1])
        bound = self._bound(t)
        if bound <= np.nextafter(t, np.inf):  # within an ulp of the stop time
            self.solver.status, self.time_event = "finished", None
            return None
        self._accumulate_stats()
        self.solver = self.make_solver(self.system, t, y, yp, bound, self.p)
        self.g_old = self._indicators(t, y, yp)
        return None

    def _accumulate_stats(self) -> None:
        for key, value in self.solver.stats().items():
            self.totals[key] = self.totals.get(key, 0) + value

    def _crossing(self, dense, g_new):
        if self.g_old is None or g_new is None or not self.g_old.size:
            return None

        def g(t: float) -> np.ndarray:
            y, yp = dense(t)
            return self._indicators(t, y, yp)

        def g_raw(t: float) -> np.ndarray:  # for the root finder: an exact zero is the crossing
            y, yp = dense(t)
            return self._indicators(t, y, yp, sided=False)

        found, t_hi, g_hi = self._first_crossing(g, g_new, g_raw)
        if not found:
            return None
        # values rounded at the size of the largest variable can put g back across zero
        rounding = 8 * np.finfo(float).eps * float(np.max(np.abs(dense(found[0][0])[0]), initial=0.0))
        # past zero at the consistent point the event restarts from, not on the interpolant: an
        # indicator of an interpolated algebraic variable can be on the new side there and back on
        # the old one once the variable is recomputed, and the relation would keep its old value
        point = self._consistent(dense)

        def g_consistent(t: float) -> np.ndarray:
            return self._indicators(t, *point(t))

        t_event, k = _past_zero(g_consistent, found[0][0], found[0][1], t_hi, g_hi, rounding)
        # relations are stored as a < b with g = a - b, so g < 0 after the crossing makes them true
        side = np.sign(g_consistent(t_event)[k])
        became = "became true" if side < 0 else "became false"
        info = self.system.event_indicators[k] if k < len(self.system.event_indicators) else None
        if info is None:
            label = f"indicator {k} {became}"
        else:
            label = f"{info.description} {became}" + (f" at {info.location}" if info.location else "")
        return t_event, label, (k, side)

    def _first_crossing(self, g, g_new, g_raw) -> tuple[list, float, np.ndarray | None]:
        """(crossings, end of the bracket, g there) in the first of SUBSTEPS parts of the step with one.

        Looking at interior points of the dense output too finds a relation
        that switches and switches back within one step (a diode conducting
        for a short pulse), which the signs at the step ends alone miss.
        """
        t_old, t_new = self.solver.t_old, self.solver.t
        lo, g_lo = t_old, self.g_old
        for j in range(1, SUBSTEPS + 1):
            hi = t_new if j == SUBSTEPS else t_old + (t_new - t_old) * j / SUBSTEPS
            g_hi = g_new if j == SUBSTEPS else g(hi)
            found = locate_events(g_raw, lo, hi, g_lo, g_hi)
            if found:
                return found, hi, g_hi
            lo, g_lo = hi, g_hi
        return [], t_new, None

    def _projection(self) -> AlgebraicProjection:
        """The projection of the current system and p; its factorization carries over between steps."""
        if self.projection is None or not self.projection.serves(self.system, self.p):
            self.projection = AlgebraicProjection(self.system, self.p, self.u, self.solver.scale)
        self.projection.scale = self.solver.scale  # error weights of the solver running now
        return self.projection

    def _consistent(self, dense):
        """t -> (y, y') of the dense output with the algebraic variables solved (`projection`) to
        rounding level: an event point is decided by margins far below the tolerance."""
        projection = AlgebraicProjection(self.system, self.p, self.u, self.solver.scale, EVENT_CONVERGED)
        if not projection.needed:
            return dense
        return lambda t: projection.point(float(t), *dense(t))

    def _record(self, dense, t_end: float) -> None:
        """Record the output times up to t_end, each made consistent (`projection`)."""
        projection = self._projection()

        def consistent(ts):
            y, yp = dense(ts)
            if projection.needed:
                y, yp = projection.points(ts, y, yp)
            return y, yp
        self.recorder.record_step(consistent, t_end, self.p)

    def _event(self, t, y, yp, cause: str):
        start = time.perf_counter()
        self.events.append((float(t), cause))
        y, yp, p, message = self.handler.handle(t, y, yp, self.p, cause)
        self.p = p
        self.recorder.overwrite_last(t, y, yp, p)
        if t >= self.t1:
            self.recorder.record_point(t, y, yp, p)
        if message is not None:
            self.t_stopped = float(t)
            return "terminated", f"terminate at t={t:.10g}: {message}"
        self._restart(self.system, t, y, yp)
        self.event_seconds += time.perf_counter() - start
        return None

    def _restart(self, system: DAESystem, t, y, yp) -> None:
        self._accumulate_stats()
        self.refined = False
        if system is not self.system and system.delays is not None and self.system.delays is not None:
            system.delays.adopt(self.system.delays)
        self.system = system
        delay.record(system, t, y, yp, self.p, self.u(t))  # the right limit of an event
        self.solver = self.make_solver(system, t, y, yp, self._bound(t), self.p) if t < self.t1 else self.solver
        if t >= self.t1:
            self.solver.status = "finished"
            self.time_event = None  # an event at t1 is the last one
        self.g_old = self._indicators(t, y, yp)
        self._keep_switched()
        self.handler.system = system
        self.handler.observe(t, y, yp, self.p)

    def _keep_switched(self) -> None:
        """The relation that caused the event stays switched at the restart point.

        Making the algebraic variables consistent can move its indicator back
        across zero by a rounding error (a diode voltage recomputed from the
        node equations); the next step would then see the same crossing again
        at the same instant, forever. Its old value takes the new side instead:
        a genuine return across zero is still a crossing.
        """
        if self.switched is None or self.g_old is None:
            return
        k, side = self.switched
        self.switched = None
        if side != 0 and np.sign(self.g_old[k]) != side:
            self.g_old[k] = side * max(abs(self.g_old[k]), np.finfo(float).tiny)

    def _violated_assert(self, dense, t_end: float):
        """(first time in the step at which an assert fails, the last good time, message), or None.

        Asserts (and the compiler's domain guards, `runtime.faults`) are checked at the step
        end; a violation is then narrowed by bisection on the dense output, so the reported time
        is that of the violation, not of the step that noticed it. A model assert keeps the
        results up to the violation; a domain fault only those before it (after it they are NaN).
        """
        system = self.system
        if system.assert_values is None:
            return None
        check = AssertCheck(system)

        def values(t: float) -> np.ndarray:
            y, yp = dense(t)
            return np.asarray(system.assert_values(t, y, yp, self.p, self.u(t)), dtype=float)

        reference = values(self.solver.t_old) if check.has_sign else None
        index = check.first(values(t_end), reference)
        if index is None:
            return None
        lo, hi = self.solver.t_old, t_end
        while hi - lo > EVENT_TOL * max(abs(hi), 1.0):
            mid = 0.5 * (lo + hi)
            found = check.first(values(mid), reference)
            lo, hi, index = (lo, mid, found) if found is not None else (mid, hi, index)
        kind = getattr(system.asserts[index], "kind", "assert") if index < len(system.asserts) else "assert"
        text = self._assert_text(index, hi, dense)
        return hi, (hi if kind == "assert" else lo), violation_message(system, index, hi, text)

    def _assert_text(self, index: int, t: float, dense) -> str | None:
        """Assert `index`'s message with its `String(x)` parts formatted at t, or None."""
        info = self.system.asserts[index] if index < len(self.system.asserts) else None
        if info is None or getattr(info, "text", None) is None:
            return None
        y, yp = dense(t)
        return info.text(t, y, yp, self.p, self.u(t))

    def _check_selection(self) -> None:
        """Switch to a better choice of the state sets' dummies; the solver keeps its history."""
        solver = self.solver
        t = solver.t
        switched = self.selection.check(self.system, t, solver.y, solver.yp, self.p, self.u(t))
        if switched is None:
            return
        self.system = self.handler.system = switched
        solver.change_system(switched)


def _non_strict(description: str) -> bool:
    """Whether the relation as written (`EventIndicator.description`) is <= or >=."""
    return "<=" in description or ">=" in description


def _past_zero(g, t_event: float, k: int, t_end: float, g_new, rounding: float) -> tuple[float, int]:
    """(t_event moved forward until g_k is clearly on its new side, k).

    The located point can sit on g_k = 0, where a strict relation such as
    `level < 0.5` has not changed yet, or so close to it that recomputing the
    algebraic variables at the event (s_rel = 0.5 - s with s rounded) puts it
    back: the event is handled where g_k has the new sign by a margin of
    PAST_ZERO times its value at the bracket end, and at least `rounding`.
    The point moves by 1, 2, 4, ... ulps, never past the bracket end.
    """
    target = np.sign(g_new[k])
    margin = min(max(PAST_ZERO * abs(g_new[k]), rounding), 0.5 * abs(g_new[k]))
    step = abs(np.spacing(t_event))  # np.spacing is negative below 0: the point would walk backwards
    while target != 0 and t_event < t_end:
        value = g(t_event)[k]
        if np.sign(value) == target and abs(value) >= margin:
            break
        t_event = min(t_end, t_event + step)
        step *= 2.0
    return t_event, k
