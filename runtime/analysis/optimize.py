"""Optimization over simulation criteria: a global search, then a local refinement.

`de+nm` follows the reference study's GA -> Nelder-Mead: scipy's differential evolution
(Storn & Price, J. Global Optim. 11, 1997) evaluates each generation's population at once
(vectorized, `updating="deferred"`), so the population goes to the run pool in parallel;
Nelder-Mead (Nelder & Mead, Comput. J. 7, 1965; scipy's bounded variant) then starts from
the best few distinct designs of the final population, the starts running side by side.
`gradient` is L-BFGS-B (Byrd, Lu, Nocedal, Zhu, SIAM J. Sci. Comput. 16, 1995) with the
exact gradient of the objective from one forward-sensitivity run per point.

Both work in unit coordinates u = (x - lo) / (hi - lo) with the objective divided by its
magnitude at the first point, so the stopping tolerances mean the same for every model.
Constraints are penalties: f + sum(weight * violation^2), violation = max(0, c - max) +
max(0, min - c). A failed run scores FAILED_VALUE, never an exception.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import differential_evolution, minimize

FAILED_VALUE = 1e20  # objective of a run that failed (finite: DE's convergence test takes a std)
OBJECTIVE = "objective"  # the criterion name under which the objective is evaluated
NM_XATOL = 1e-7  # Nelder-Mead: simplex size in unit coordinates
NM_FATOL = 1e-11  # Nelder-Mead: spread of the normalized objective over the simplex
SIMPLEX_SIZE = 0.05  # initial Nelder-Mead simplex: this fraction of each parameter's range


@dataclass(frozen=True)
class Constraint:
    """A penalty on a criterion: weight * (max(0, c - upper) + max(0, lower - c))^2."""

    criterion: str
    lower: float | None = None
    upper: float | None = None
    weight: float = 1.0

    def penalty(self, value: float) -> float:
        if math.isnan(value):
            return FAILED_VALUE
        violation = max(0.0, value - self.upper) if self.upper is not None else 0.0
        violation += max(0.0, self.lower - value) if self.lower is not None else 0.0
        return self.weight * violation * violation


@dataclass
class OptimizationResult:
    """The optimum found and how it was found."""

    x: dict[str, float]
    """The best parameter values."""
    fun: float
    """The objective there, penalties included."""
    criteria: dict[str, float]
    """Every criterion at the optimum."""
    success: bool
    message: str
    nfev: int
    """Simulations run."""
    history: list[dict] = field(default_factory=list)
    """Every evaluation in order: phase, parameters, objective, criteria, status, message."""
    method: str = ""
    seconds: float = 0.0


class Evaluator:
    """Objective values of designs, through a run pool, with every evaluation recorded.

    `evaluate(points, phase)` takes unit-coordinate points (S, N) and returns their objective
    values divided by `scale` (set from the first point); runs of a batch go out together.
    """

    def __init__(self, names: list[str], bounds: np.ndarray, run_many: Callable, constraints: list[Constraint]):
        self.names, self.bounds = names, bounds
        self.run_many, self.constraints = run_many, constraints
        self.history: list[dict] = []
        self.scale: float | None = None

    def to_params(self, u: np.ndarray) -> dict[str, float]:
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        x = lo + np.clip(u, 0.0, 1.0) * (hi - lo)
        return dict(zip(self.names, map(float, x)))

    def total(self, record: dict) -> float:
        value = record.get(OBJECTIVE, math.nan)
        if record.get("status") == "failed" or not np.isfinite(value):
            return FAILED_VALUE
        return value + sum(c.penalty(record.get(f"constraint{k}", math.nan)) for k, c in enumerate(self.constraints))

    def evaluate(self, points: np.ndarray, phase: str, sink: list | None = None) -> np.ndarray:
        """Normalized objective values; the evaluations go to `sink` (default: the history)."""
        sink = self.history if sink is None else sink
        params = [self.to_params(u) for u in np.atleast_2d(points)]
        records = self.run_many(params)
        values = np.array([self.total(r) for r in records])
        if self.scale is None:
            finite = values[values < FAILED_VALUE]
            self.scale = float(abs(finite[0])) if finite.size and finite[0] != 0 else 1.0
        for p, r, v in zip(params, records, values):
            sink.append({"evaluation": len(sink) + 1, "phase": phase, **p, **r, "objective": v})  # v: penalized
        return values / self.scale

    def best(self) -> dict:
        return min(self.history, key=lambda h: h["objective"])


def unit_bounds(n: int) -> list[tuple[float, float]]:
    return [(0.0, 1.0)] * n


def _nelder_mead_start(evaluator: Evaluator, u0: np.ndarray, k: int):
    """A deferred Nelder-Mead run from u0 whose evaluations are recorded under phase `nm{k}`."""
    records: list[dict] = []

    def objective(u: np.ndarray) -> float:  # records kept apart: merged in start order, not finish order
        return float(evaluator.evaluate(np.asarray(u)[None, :], f"nm{k}", records)[0])

    def run():
        n = len(u0)
        simplex = np.vstack([u0] + [np.clip(u0 + SIMPLEX_SIZE * np.eye(n)[j] * (1 if u0[j] < 0.5 else -1), 0, 1)
                                    for j in range(n)])
        result = minimize(objective, u0, method="Nelder-Mead", bounds=unit_bounds(n),
                          options={"xatol": NM_XATOL, "fatol": NM_FATOL, "initial_simplex": simplex,
                                   "maxfev": 400 * n})
        return bool(result.success), records
    return run


def merge_histories(evaluator: Evaluator, histories: list[list[dict]]) -> None:
    """Append the per-start histories in start order, renumbering the evaluations."""
    for records in histories:
        for record in records:
            record["evaluation"] = len(evaluator.history) + 1
            evaluator.history.append(record)


def _distinct_best(population: np.ndarray, energies: np.ndarray, count: int) -> list[np.ndarray]:
    """The `count` best designs of the population, skipping near-duplicates (1e-6 in unit coordinates)."""
    chosen: list[np.ndarray] = []
    for k in np.argsort(energies, kind="stable"):
        if all(np.max(np.abs(population[k] - c)) > 1e-6 for c in chosen):
            chosen.append(population[k])
        if len(chosen) >= count:
            break
    return chosen


def gradient_descent(evaluator: Evaluator, value_and_gradient: Callable, u0: np.ndarray,
                     maxiter: int = 100) -> tuple[bool, str]:
    """L-BFGS-B on the unit box with exact gradients: value_and_gradient(params) -> (record, gradient
    of the penalized objective with respect to the parameters, in parameter units)."""
    span = evaluator.bounds[:, 1] - evaluator.bounds[:, 0]

    def fun(u):
        params = evaluator.to_params(u)
        record, grad = value_and_gradient(params)
        value = evaluator.total(record)
        if evaluator.scale is None:
            evaluator.scale = abs(value) if 0 < value < FAILED_VALUE else 1.0
        evaluator.history.append({"evaluation": len(evaluator.history) + 1, "phase": "lbfgsb", **params,
                                  **record, "objective": value})
        if value >= FAILED_VALUE:
            return FAILED_VALUE / evaluator.scale, np.zeros_like(u)
        return value / evaluator.scale, np.asarray(grad, float) * span / evaluator.scale

    result = minimize(fun, np.clip(u0, 0, 1), jac=True, method="L-BFGS-B", bounds=unit_bounds(len(u0)),
                      options={"maxiter": maxiter, "ftol": 1e-15, "gtol": 1e-10})
    return bool(result.success), f"L-BFGS-B: {result.message}"


def optimize(evaluator: Evaluator, method: str, seed: int | None = None, *, options: dict | None = None,
             value_and_gradient: Callable | None = None, parallel: bool = False) -> OptimizationResult:
    """Run `method` ('de+nm' or 'gradient') and gather the result (see the module docstring)."""
    options = dict(options or {})
    started = time.perf_counter()
    if method == "de+nm":
        success, message = _de_nm(evaluator, seed, options, parallel)
    elif method == "gradient":
        x0 = options.get("x0")
        u0 = np.full(len(evaluator.names), 0.5) if x0 is None else \
            (np.asarray(x0, float) - evaluator.bounds[:, 0]) / (evaluator.bounds[:, 1] - evaluator.bounds[:, 0])
        success, message = gradient_descent(evaluator, value_and_gradient, u0, int(options.get("maxiter", 100)))
    else:
        raise ValueError(f"unknown method {method!r}; choose 'de+nm' or 'gradient'")
    best = evaluator.best()
    criteria = {k: v for k, v in best.items() if k not in ("evaluation", "phase", "objective", *evaluator.names)}
    return OptimizationResult(x={n: best[n] for n in evaluator.names}, fun=float(best["objective"]),
                              criteria=criteria, success=success and best["objective"] < FAILED_VALUE,
                              message=message, nfev=len(evaluator.history), history=evaluator.history,
                              method=method, seconds=time.perf_counter() - started)


def _de_nm(evaluator: Evaluator, seed, options: dict, parallel: bool) -> tuple[bool, str]:
    """de_nelder_mead with the per-start histories merged in start order (reproducible)."""
    n = len(evaluator.names)
    de = differential_evolution(lambda u: evaluator.evaluate(u.T, "de"), unit_bounds(n), rng=seed,
                                maxiter=int(options.get("maxiter", 30)), popsize=int(options.get("popsize", 10)),
                                tol=float(options.get("tol", 1e-6)), polish=False, vectorized=True,
                                updating="deferred", init="latinhypercube")
    starts = _distinct_best(de.population, de.population_energies, int(options.get("polish", 3)))
    runs = [_nelder_mead_start(evaluator, u, k + 1) for k, u in enumerate(starts)]
    if parallel and len(runs) > 1:  # each start calls the pool on its own: side by side on the workers
        with ThreadPoolExecutor(len(runs)) as threads:
            results = list(threads.map(lambda run: run(), runs))
    else:
        results = [run() for run in runs]
    merge_histories(evaluator, [records for _, records in results])
    converged = sum(1 for ok, _ in results if ok)
    return converged > 0, (f"differential evolution: {de.message}; Nelder-Mead from {len(starts)} designs, "
                           f"{converged} converged")
