"""Event handling: `when` branches, event iteration, re-initialization, chattering diagnosis.

At an event time t_e (a located zero crossing or a scheduled time event):

1. The conditions of every `when` branch are evaluated at the right limit;
   a branch fires when its condition is true now and was false before
   (Modelica's edge semantics), and of the branches of one `when` only the
   first firing one acts (`elsewhen` priority).
2. Its actions run on the values before the event (`pre`): discrete
   variables are assigned (they live in p), states reinitialised.
3. Event iteration: while discrete variables change, conditions are
   evaluated again with the new values as `pre` (at most MAX_ITERATIONS).
4. The algebraic variables and y' are made consistent with the states
   held, and the integrator restarts at order 1.

Many events in a vanishing span of time is chattering (or Zeno behaviour):
the run stops with the indicator, its source line and a hint.

The initial event (`initial_event`) follows the consistent initialization at
t0: the conditions are evaluated with `initial()` true against their values
with it false, so exactly the branches that `initial()` makes true fire
(`when initial() then ... end when`, Modelica §8.6), with event iteration and
re-initialization as at any event. Then the initialization ends: the branches
that become true as initial() turns false fire (`when not initial()`). In the equations initial() is held like a
relation: generated code whose `relation_values` takes the keyword `initial`
gets True during the initialization and the initial event, and False after it
(`if initial() then a else b` uses a in the initialization problem only).
"""

from __future__ import annotations

import inspect
from collections import deque
from dataclasses import replace

import numpy as np

from .initialization import initialize
from .system import DAESystem

ARITHMETIC = (ArithmeticError, ValueError)
"""What a generated when-clause raises on a value outside its domain (a division by zero, a math
domain error): a failure of the run, located at the clause, not an internal error."""
MAX_ITERATIONS = 20  # event iterations before declaring the discrete equations non-convergent
CHATTER_COUNT = 50  # this many events ...
CHATTER_SPAN = 1e-6  # ... within this fraction of the simulated interval is chattering or Zeno behaviour


def takes_initial(fn) -> bool:
    """Whether the generated function `fn` takes the keyword `initial` (the value of initial())."""
    return fn is not None and "initial" in inspect.signature(fn).parameters


def update_relations(system: DAESystem, t, y, yp, p, u, initial: bool = False) -> np.ndarray:
    """p with the held relation values recomputed at (t, y, y'); `initial`: with initial() true."""
    r0, r1 = system.relations
    if r1 <= r0 or system.relation_values is None:
        return p
    p = np.array(p, float)
    flag = {"initial": True} if initial and takes_initial(system.relation_values) else {}
    # after initialization a relation holds its right limit: at a time event t* = 0.5 the
    # relation `time > 0.5` is already true for the time that follows (it is false at t* itself)
    t_after = float(t) if initial else float(np.nextafter(t, np.inf))
    p[r0:r1] = system.relation_values(t_after, y, yp, p, u, **flag)
    return p


def check_schedule(system: DAESystem, t0: float, p) -> None:
    """EventError ER014 when a `sample` interval (an expression of parameters) is not positive
    for the parameter values `p`: the schedule is checked before anything evaluates `sample`."""
    if system.next_time_event is None:
        return
    try:
        system.next_time_event(t0, p, True)
    except ValueError as exc:
        if not str(exc).startswith("error[ER014]"):
            raise
        raise EventError(str(exc)) from None


def initialize_consistently(system: DAESystem, t0: float, p, u,
                            simplified: DAESystem | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(y, y', p) at t0 with the relations held at values that agree with the solution found
    (initial() is true in the initialization problem)."""
    check_schedule(system, t0, p)
    y, yp = np.asarray(system.y0, float), np.zeros(system.n)
    p = update_relations(system, t0, y, yp, p, u, initial=True)
    for _ in range(MAX_ITERATIONS):
        y, yp = initialize(system, t0, p, u, simplified=simplified)
        settled = update_relations(system, t0, y, yp, p, u, initial=True)
        if np.array_equal(settled, p):
            return y, yp, p
        p = settled
    raise EventError(f"error[ER012]: initialization at t={t0:.10g} does not settle: relations keep "
                     "changing between the initial solutions")


def initial_event(system: DAESystem, t0: float, t1: float, y, yp, p, u):
    """(y, y', p, terminate message or None) after the initial event at t0 (module docstring).

    The branches that initial() makes true act; then initial() becomes false, and the
    relations that held initial() in the equations (`if initial() then a else b`) change,
    with the algebraic variables and y' made consistent again. The point is returned
    unchanged when neither happens.
    """
    handler = EventHandler(system, t0, t1, y, yp, p, u)
    message = None
    if takes_initial(system.when_conditions):
        y, yp, p, message = handler.handle(t0, y, yp, p, "initial()", initial=True)
        if message is None:
            y, yp, p, message = handler.start(t0, y, yp, p)
    if message is None and takes_initial(system.relation_values):
        after = update_relations(system, t0, y, yp, p, u(t0))
        if not np.array_equal(after, p):
            y, yp, p = handler.settle(t0, y, yp, after)
    return y, yp, p, message


class EventError(Exception):
    """An event that cannot be resolved: no fixed point, or chattering."""


class EventHandler:
    """Keeps the `when` condition values between events and applies the event semantics."""

    def __init__(self, system: DAESystem, t0: float, t1: float, y, yp, p, u):
        self.system = system
        self.u = u
        self.span = max(t1 - t0, 1e-300)
        self.recent: deque = deque(maxlen=CHATTER_COUNT)
        self.left = (np.asarray(y, float), np.asarray(yp, float))
        self.conditions = self._conditions(t0, y, yp, p, p)

    def _conditions(self, t, y, yp, p, pp, left=None, initial: bool = False) -> np.ndarray:
        """Values of the `when` conditions; `left` = (y, y') that `pre` reads inside edge/change."""
        fn = self.system.when_conditions
        if fn is None:
            return np.zeros(0, dtype=bool)
        py, pyp = left if left is not None else (y, yp)
        flag = {"initial": True} if initial else {}
        # a relation of time holds its right limit, as in `update_relations`: at the time event of
        # `when time > 0.5` the condition is true (at 0.5 itself it is not, and nothing would fire)
        t_after = float(t) if initial else float(np.nextafter(t, np.inf))
        return np.asarray(fn(t_after, y, yp, p, self.u(t), pp, py, pyp, **flag), dtype=bool)

    def observe(self, t, y, yp, p) -> None:
        """Remember the conditions at an accepted point (they are `pre` for the next event)."""
        self.left = (np.asarray(y, float), np.asarray(yp, float))
        self.conditions = self._conditions(t, y, yp, p, p)

    def handle(self, t: float, y, yp, p, cause: str,
               initial: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray, str | None]:
        """(y, y', p, terminate message or None) after the event at t; see the module docstring.

        `initial` makes it the initial event: initial() is true, and a point where no branch
        fires is returned as it is.
        """
        if not initial:
            self._check_chattering(t, cause)
        y0, yp0, p0 = y, yp, p
        y, p, message, acted = self._iterate(t, np.array(y, float), yp, np.array(p, float), initial)
        if initial and not acted:
            return y0, yp0, p0, None
        y, yp, p = self.settle(t, y, yp, p, initial)
        return y, yp, p, message

    def start(self, t: float, y, yp, p) -> tuple[np.ndarray, np.ndarray, np.ndarray, str | None]:
        """The event at the end of the initialization: the branches it makes true act, such as
        `when not initial()` (MLS 8.6: the conditions during the initialization are their `pre`
        values). The point is returned as it is when none does."""
        during = self._conditions(t, y, yp, p, p, initial=True)
        if not self._fired(self._conditions(t, y, yp, p, p), during):
            return y, yp, p, None
        self.conditions = during
        return self.handle(t, y, yp, p, "the end of the initialization")

    def settle(self, t: float, y, yp, p, initial: bool = False):
        """(y, y', p): the algebraic variables and y' re-initialised, until the relations agree."""
        for _ in range(MAX_ITERATIONS):
            y, yp = self._reinitialize(t, y, yp, p)
            settled = update_relations(self.system, t, y, yp, p, self.u(t), initial)
            if np.array_equal(settled, p):
                break
            p = settled
        return y, yp, p

    def _iterate(self, t: float, y, yp, p, initial: bool):
        """Event iteration: (y, p, terminate message or None, whether any branch fired)."""
        before = self._conditions(t, y, yp, p, p) if initial else self.conditions
        message, acted = None, False
        left = self.left  # the first evaluation sees the relations' values before the event
        for _ in range(MAX_ITERATIONS):
            p = update_relations(self.system, t, y, yp, p, self.u(t), initial)
            now = self._conditions(t, y, yp, p, p, left, initial)
            left = None
            fired = self._fired(now, before)
            if not fired:
                self.conditions = now
                return y, p, message, acted
            pre_p = p.copy()
            y, p, message = self._apply(fired, t, y, yp, p, pre_p, initial)
            before, acted = now, True
            if message is not None or np.array_equal(p[slice(*self.system.discrete)],
                                                     pre_p[slice(*self.system.discrete)]):
                self.conditions = self._conditions(t, y, yp, p, pre_p, initial=initial)
                return y, p, message, acted
        raise EventError(f"error[ER011]: event iteration at t={t:.10g} did not converge: the discrete "
                         f"variables keep changing after {MAX_ITERATIONS} iterations")

    def _fired(self, now: np.ndarray, before: np.ndarray) -> list[int]:
        """Branches that fire: rising edge, first of its clause only. A branch whose condition stays
        true fires no more and does not hold back the elsewhen branches after it (MLS 8.3.5: only
        a when-clause that is activated inactivates the following elsewhen; Compliance suite
        Algorithms.When.ElseWhenStatement)."""
        fired, taken = [], set()
        for k, info in enumerate(self.system.when_info):
            clause = info["clause"]
            if now[k] and not before[k] and clause not in taken:
                fired.append(k)
                taken.add(clause)
        return fired

    def _apply(self, fired, t, y, yp, p, pre_p, initial: bool = False):
        new_y, new_p, message = y.copy(), p.copy(), None
        flag = {"initial": True} if initial else {}
        for k in fired:
            try:
                ky, kp, text = self.system.when_actions[k](t, y, yp, p, self.u(t), pre_p, **flag)
            except ARITHMETIC as exc:  # a division by zero in an assignment: the run fails, results kept
                location = self.system.when_info[k].get("location", "") if k < len(self.system.when_info) else ""
                where = f" at {location}" if location else ""
                raise EventError(f"error[ER013]: the `when` clause{where} cannot be evaluated at t={t:.10g}: "
                                 f"{_arithmetic_text(exc)}") from None
            changed_y = ky != y
            changed_p = kp != p
            new_y[changed_y], new_p[changed_p] = ky[changed_y], kp[changed_p]
            message = message or text
        return new_y, new_p, message

    def _reinitialize(self, t, y, yp, p):
        """Algebraic variables and y' consistent with the (possibly reinitialised) states."""
        system = self.system
        held = replace(system, y0=y, yp0=yp, fixed=np.array(system.differential, bool), init_residual=None,
                       init_jacobian=None, start_values=None, refine_start=None)
        return initialize(held, t, p, self.u(t))

    def _check_chattering(self, t: float, cause: str) -> None:
        self.recent.append(t)
        if len(self.recent) == CHATTER_COUNT and self.recent[-1] - self.recent[0] <= CHATTER_SPAN * self.span:
            raise EventError(
                f"error[ER010]: chattering or Zeno behaviour at t={t:.10g}: {CHATTER_COUNT} events within "
                f"{self.recent[-1] - self.recent[0]:.3g} s, the last caused by {cause}. "
                "hint: add hysteresis, wrap the relation in noEvent(...) if it needs no event, "
                "or use a smoothed law")


def _arithmetic_text(exc: Exception) -> str:
    """`division by zero` for Python's `float division by zero`, else the exception's own words."""
    text = str(exc) or type(exc).__name__
    return "division by zero" if "division by zero" in text else text

