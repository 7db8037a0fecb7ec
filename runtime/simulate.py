"""`simulate`: consistent initialization, integration with BDF or Radau IIA, outputs on a time grid.

Solver failure is never an exception here: the result says 'failed', the time
reached and why, and keeps the trajectories computed up to that time.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from . import delay
from .base import DaeSolver
from .events import EventError, initial_event, initialize_consistently
from .faults import first_nonfinite_output, initialization_hint, value_text
from .initialization import InitializationError
from .loop import Run
from .result import SimulationResult
from .system import DAESystem

DEFAULT_POINTS = 500  # output points when neither `interval` nor `points` is given


def solver_class(name: str) -> type[DaeSolver]:
    """The solver class for 'bdf' or 'radau'."""
    key = name.lower()
    if key == "bdf":
        from .bdf import BDF

        return BDF
    if key in ("radau", "radau5", "radauiia"):
        from .radau import Radau

        return Radau
    raise ValueError(f"unknown solver {name!r}; choose 'bdf' or 'radau'")


def resolve_params(system: DAESystem, params: dict[str, float] | None) -> np.ndarray:
    """system.p with the named overrides applied, then `param_update` (dependent parameters)."""
    p = np.array(system.p, dtype=float)
    index = {name: i for i, name in enumerate(system.param_names)}
    for name, value in (params or {}).items():
        if name not in index:
            raise KeyError(f"unknown parameter {name!r}; parameters are: {', '.join(system.param_names)}")
        p[index[name]] = float(value)
    if system.param_update is not None:
        p = np.asarray(system.param_update(p), dtype=float)
    return p


def input_function(system: DAESystem, inputs: dict | None) -> Callable[[float], np.ndarray]:
    """u(t) from {name: constant | callable(t) | (times, values)}; unnamed inputs keep their defaults."""
    defaults = np.zeros(len(system.input_names))
    given = np.asarray(system.input_defaults, float)
    defaults[:len(given)] = given[:len(defaults)]
    index = {name: i for i, name in enumerate(system.input_names)}
    varying: list[tuple[int, Callable]] = []
    for name, spec in (inputs or {}).items():
        if name not in index:
            raise KeyError(f"unknown input {name!r}; inputs are: {', '.join(system.input_names) or 'none'}")
        if callable(spec):
            varying.append((index[name], spec))
        elif isinstance(spec, (tuple, list)) and len(spec) == 2:
            times, values = (np.asarray(a, float) for a in spec)
            varying.append((index[name], lambda t, a=times, b=values: np.interp(t, a, b)))
        else:
            defaults[index[name]] = float(spec)
    if not varying:
        return lambda t: defaults

    def u(t: float) -> np.ndarray:
        values = defaults.copy()
        for i, fn in varying:
            values[i] = fn(t)
        return values

    return u


def output_grid(t0: float, t1: float, interval: float | None, points: int | None) -> np.ndarray:
    """Output times from t0 to t1 inclusive: every `interval`, or `points` evenly spaced."""
    if interval is not None:
        if interval <= 0:
            raise ValueError("interval must be positive")
        count = (t1 - t0) / interval
        if abs(count - round(count)) < 1e-9 * max(count, 1.0):
            return np.linspace(t0, t1, int(round(count)) + 1)
        return np.append(np.arange(t0, t1, interval), t1)
    return np.linspace(t0, t1, max(int(points or DEFAULT_POINTS), 2))


class _Recorder:
    """Collects y and y' at the output grid as the solver advances.

    Storage grows with the results (doubling from `FIRST_CAPACITY` columns), so a long grid costs
    memory only as far as the run gets: a run that fails, or is interrupted, early on a grid of
    millions of points has allocated little. A step that spans many output times is recorded in
    blocks of `BLOCK` times, so an interrupt never waits for one huge array operation.
    """

    FIRST_CAPACITY = 1024
    BLOCK = 4096

    def __init__(self, grid: np.ndarray, n: int, p: np.ndarray):
        self.grid = grid
        self.p0 = np.asarray(p, float)
        capacity = min(len(grid), self.FIRST_CAPACITY)
        self._y = np.zeros((n, capacity))
        self._yp = np.zeros((n, capacity))
        self._p = np.repeat(self.p0[:, None], capacity, axis=1)
        """Parameters per output time: the discrete variables among them change at events."""
        self.count = 0

    @property
    def y(self) -> np.ndarray:
        return self._y

    @property
    def yp(self) -> np.ndarray:
        return self._yp

    @property
    def p(self) -> np.ndarray:
        return self._p

    def _reserve(self, stop: int) -> None:
        """Room for columns up to `stop` (grown by doubling, never past the grid)."""
        capacity = self._y.shape[1]
        if stop <= capacity:
            return
        new = min(max(stop, 2 * capacity), len(self.grid))
        self._y = _grown(self._y, new, 0.0)
        self._yp = _grown(self._yp, new, 0.0)
        self._p = _grown(self._p, new, None, self.p0)

    def record_first(self, y: np.ndarray, yp: np.ndarray, p: np.ndarray | None = None) -> None:
        self._y[:, 0], self._yp[:, 0] = y, yp
        if p is not None:
            self._p[:, 0] = p
        self.count = 1

    def overwrite_last(self, t: float, y: np.ndarray, yp: np.ndarray, p: np.ndarray) -> None:
        """At an event on an output time, show the value after the event there (the right limit)."""
        if self.count and abs(self.grid[self.count - 1] - t) <= 1e-12 * max(1.0, abs(t)):
            k = self.count - 1
            self._y[:, k], self._yp[:, k], self._p[:, k] = y, yp, p

    def record_point(self, t: float, y: np.ndarray, yp: np.ndarray, p: np.ndarray) -> None:
        """At an event on the next output time (the stop time, where no step follows), record the
        value after the event there."""
        if self.count < len(self.grid) and abs(self.grid[self.count] - t) <= 1e-12 * max(1.0, abs(t)):
            k = self.count
            self.y[:, k], self.yp[:, k], self.p[:, k] = y, yp, p
            self.count += 1

    def record_step(self, dense, t_new: float, p: np.ndarray | None = None) -> None:
        if self.count >= len(self.grid) or t_new < self.grid[self.count]:
            return  # most steps end before the next output time (the common case, kept cheap)
        stop = int(np.searchsorted(self.grid, t_new, side="right"))
        while self.count < stop:
            end = min(stop, self.count + self.BLOCK)
            self._reserve(end)
            y, yp = dense(self.grid[self.count:end])
            self._y[:, self.count:end], self._yp[:, self.count:end] = y, yp
            if p is not None:
                self._p[:, self.count:end] = np.asarray(p, float)[:, None]
            self.count = end


def _grown(array: np.ndarray, columns: int, fill, column_fill: np.ndarray | None = None) -> np.ndarray:
    """`array` with more columns, the new ones `fill` (or the vector `column_fill` in each)."""
    out = np.empty((array.shape[0], columns))
    out[:, :array.shape[1]] = array
    out[:, array.shape[1]:] = fill if column_fill is None else column_fill[:, None]
    return out


def simulate(system: DAESystem, t0: float = 0.0, t1: float = 1.0, *, solver: str = "bdf",
             rtol: float = 1e-6, atol: float = 1e-8, interval: float | None = None,
             points: int | None = None, params: dict[str, float] | None = None,
             inputs: dict | None = None, max_step: float = np.inf,
             first_step: float | None = None, algebraic_error_test: bool = False,
             simplified: DAESystem | None = None, run_factory: Callable | None = None) -> SimulationResult:
    """Integrate `system` from t0 to t1 and return its trajectories on the output grid.

    `params` overrides parameters by name; `inputs` gives each top-level input as a constant,
    a function of t or a (times, values) table (linear interpolation). Unknown names raise
    KeyError; a failure of initialization or integration gives status 'failed' instead.
    `algebraic_error_test` includes the algebraic variables in the local error test
    (see `DaeSolver`, item 8). `simplified` is the system with every `homotopy(actual,
    simplified)` replaced by its simplified argument, for the initialization (`initialize`).
    `run_factory(cls, options, system, t0, t1, y0, yp0, p, u, recorder)`, when given, builds
    the `loop.Run` (an analysis whose solvers carry more than the state, e.g. sensitivities).
    """
    cls = solver_class(solver)
    p = resolve_params(system, params)
    u = input_function(system, inputs)
    grid = output_grid(float(t0), float(t1), interval, points)
    recorder = _Recorder(grid, system.n, p)
    max_step = min(max_step, delay.start(system, p))
    timings: dict[str, float] = {}
    start = time.perf_counter()
    try:
        y0, yp0, p = initialize_consistently(system, t0, p, u(t0), simplified=simplified)
        y0, yp0, p, message = initial_event(system, t0, t1, y0, yp0, p, u)
    except (InitializationError, EventError) as exc:
        timings["initialize"] = time.perf_counter() - start
        hint = initialization_hint(system, t0, p, u)
        return _result(system, recorder, p, u, "failed", f"{exc} (at t={t0:.10g}){hint}", t0, {}, timings, [])
    except KeyboardInterrupt:
        return _result(system, recorder, p, u, "interrupted", f"interrupted at t={t0:.10g} (initialization)",
                       t0, {}, timings, [])
    timings["initialize"] = time.perf_counter() - start
    recorder.record_first(y0, yp0, p)
    if message is not None:  # terminate() in `when initial()`
        return _result(system, recorder, p, u, "terminated", f"terminate at t={t0:.10g}: {message}", t0, {},
                       timings, [])
    if system.n == 0:  # outputs depend on t, p and u only: walk through time and its events
        from .noneleft import NoUnknowns

        cls = NoUnknowns
    start = time.perf_counter()

    options = {"rtol": rtol, "atol": atol, "u": u, "max_step": max_step, "first_step": first_step,
               "algebraic_error_test": algebraic_error_test}

    def make_solver(sys_, t, y, yp, t_bound, p_):
        return cls(sys_, t, y, yp, t_bound, p=p_, **options)

    if run_factory is None:
        run = Run(make_solver, system, t0, t1, y0, yp0, p, u, recorder)
    else:
        run = run_factory(cls, options, system, t0, t1, y0, yp0, p, u, recorder)
    try:
        status, message = run.run()
    except KeyboardInterrupt:  # Ctrl-C: the results so far are the result, marked as such
        status, message = "interrupted", f"interrupted at t={run.t:.10g}"
    timings["integrate"] = time.perf_counter() - start
    return _result(system, recorder, run.p, u, status, message, run.t, run.stats(), timings, run.events)


def _result(system: DAESystem, recorder: _Recorder, p: np.ndarray, u: Callable, status: str, message: str,
            t_reached: float, stats: dict, timings: dict, events: list) -> SimulationResult:
    """Assemble the SimulationResult from the recorded y, y' (outputs evaluated here).

    An output that is not finite at some output time ends the result before that time, as a
    failure naming the variable (`runtime.faults`): a run never reports success over NaN.
    """
    start = time.perf_counter()
    m = recorder.count
    t = recorder.grid[:m]
    y, yp, pt = recorder.y[:, :m], recorder.yp[:, :m], recorder.p[:, :m]
    names = list(system.names)
    seen = set(names) | set(system.param_names[slice(*system.discrete)])
    keep = [i for i, name in enumerate(system.output_names) if name not in seen]
    values = None
    if keep and system.outputs is not None:
        values = np.zeros((len(keep), 0))
        if m:
            values = np.column_stack([np.asarray(system.outputs(t[j], y[:, j], yp[:, j], pt[:, j], u(t[j])),
                                                 float) for j in range(m)])[keep]
        fault = first_nonfinite_output(values)
        if fault is not None:
            column, row = fault
            name = system.output_names[keep[row]]
            status, t_reached = "failed", float(t[column])
            message = (f"error[ER004]: `{name}` is {value_text(values[row, column])} at t={t_reached:.10g}; "
                       "the results end before that time")
            m, t = column, t[:column]
            y, yp, pt, values = y[:, :m], yp[:, :m], pt[:, :m], values[:, :m]
    rows = [y]
    d0, d1 = system.discrete
    if d1 > d0:
        rows.append(pt[d0:d1])
        names += list(system.param_names[d0:d1])
    if values is not None:
        rows.append(values)
        names += [system.output_names[i] for i in keep]
    seen = set(names)
    param_keep = [i for i, name in enumerate(system.param_names) if name not in seen]
    timings["outputs"] = time.perf_counter() - start
    return SimulationResult(
        t=t, names=names + [system.param_names[i] for i in param_keep], trajectories=np.vstack(rows),
        trajectory_names=names, param_names=[system.param_names[i] for i in param_keep],
        params=p[param_keep], status=status, message=message, t_reached=float(t_reached), stats=stats,
        timings=timings, events=events)
