"""The API of the analyses on one compiled model: sweeps (here), optimization, sensitivities.

The numerical work lives in `runtime.analysis` (numpy and scipy only, so it runs on workers);
this module checks the user's request against the model (names, structural parameters,
bounds), turns it into runs and shapes the answer (a pandas table).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from .runtime.analysis.criteria import CriterionError, check_all, criteria_map
from .runtime.analysis.runs import CompiledSource, RunPool, grid, latin_hypercube, zipped
from .session import ModelUsageError, check_parameters

DESIGNS = ("grid", "zip", "lhs")


def compiled_source(model) -> CompiledSource:
    """The model's generated module as workers receive it (state sets switch in the runtime alone)."""
    return CompiledSource(model.compiled.source)


def model_criteria(model, criteria) -> dict:
    """{name: criterion}, each parsed and checked against the model's variable names."""
    try:
        named = criteria_map(criteria)
        check_all(named, variable_names(model.system))
    except CriterionError as exc:
        raise ModelUsageError(str(exc)) from None
    return named


def variable_names(system) -> list[str]:
    """Every name a result of `system` holds."""
    return list(system.names) + list(system.output_names) + list(system.param_names)


class ProgressText:
    """`progress(done, total)` drawing `[####----] done/total runs` on stderr (a terminal only)."""

    def __init__(self, what: str = "runs", stream=None, width: int = 30):
        self.what, self.stream, self.width = what, stream or sys.stderr, width
        self.started = time.monotonic()
        self.drawn = False

    def __call__(self, done: int, total: int) -> None:
        fraction = done / total if total else 1.0
        filled = int(round(fraction * self.width))
        elapsed = time.monotonic() - self.started
        self.stream.write(f"\r[{'#' * filled}{'-' * (self.width - filled)}] {done}/{total} {self.what}"
                          f"  {elapsed:6.1f} s")
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()


def progress_callback(progress):
    """None, a callable(done, total), or True (a bar on a terminal's stderr)."""
    if progress is True:
        return ProgressText() if sys.stderr.isatty() else None
    return progress or None


def design_runs(values, design: str = "grid", samples: int | None = None, seed: int | None = None) -> list[dict]:
    """The parameter sets of a sweep: every combination (grid), the lists side by side (zip),
    a Latin hypercube of `samples` points in (lo, hi) bounds (lhs), or given as a list of dicts."""
    if isinstance(values, (list, tuple)):
        return [dict(v) for v in values]
    if hasattr(values, "to_dict") and hasattr(values, "columns"):  # a DataFrame of runs
        return values.to_dict("records")
    if design not in DESIGNS:
        raise ModelUsageError(f"unknown design `{design}`; choose one of {', '.join(DESIGNS)}")
    if design == "lhs":
        bounds = {name: _bounds(name, spec) for name, spec in values.items()}
        if samples is None:
            raise ModelUsageError("a Latin-hypercube sweep needs `samples` (the number of runs)")
        try:
            return latin_hypercube(bounds, int(samples), seed)
        except ValueError as exc:
            raise ModelUsageError(str(exc)) from None
    lists = {name: _values(name, spec) for name, spec in values.items()}
    try:
        return grid(lists) if design == "grid" else zipped(lists)
    except ValueError as exc:
        raise ModelUsageError(str(exc)) from None


def _values(name: str, spec) -> list[float]:
    values = [spec] if np.isscalar(spec) else list(spec)
    try:
        return [float(v) for v in values]
    except (TypeError, ValueError):
        raise ModelUsageError(f"`{name}`: the values of a sweep must be numbers, got {spec!r}") from None


def _bounds(name: str, spec) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in spec)
    except (TypeError, ValueError):
        raise ModelUsageError(f"`{name}`: give bounds (lo, hi), got {spec!r}") from None
    if not lo <= hi:
        raise ModelUsageError(f"`{name}`: the lower bound {lo:g} is above the upper bound {hi:g}")
    return lo, hi


def sweep(model, values, criteria=None, *, design: str = "grid", samples: int | None = None,
          seed: int | None = None, workers: int | None = None, scheduler=None, progress=True, **simulate):
    """A parameter study: one run per parameter set, one compile (see `Model.sweep`)."""
    runs = design_runs(values, design, samples, seed)
    names = list(dict.fromkeys(name for run in runs for name in run))  # in order of appearance
    check_parameters(model.system, dict.fromkeys(names, 0.0))
    settings = model.settings(**simulate)
    named = model_criteria(model, criteria)
    bar = progress_callback(progress)
    try:
        with RunPool(compiled_source(model), settings, named, workers, scheduler, model.system) as pool:
            records = pool.map(runs, bar)
    finally:
        if isinstance(bar, ProgressText):
            bar.close()
    return _table(runs, names, records, named)


def _table(runs: list[dict], names: list[str], records: list[dict], criteria: dict):
    import pandas as pd

    rows = [{**{n: run.get(n, np.nan) for n in names}, **record} for run, record in zip(runs, records)]
    columns = names + list(criteria) + ["status", "message", "seconds"]
    table = pd.DataFrame(rows, columns=columns)
    table.attrs["parameters"] = list(names)
    table.attrs["criteria"] = list(criteria)
    return table


def to_xarray(table):
    """A grid sweep's table as an xarray Dataset with one dimension per parameter (needs xarray)."""
    try:
        import xarray  # noqa: F401 - pandas' to_xarray imports it
    except ImportError:
        raise ModelUsageError("to_xarray needs xarray: pip install xarray") from None
    names = table.attrs.get("parameters") or []
    if not names:
        raise ModelUsageError("the table has no parameter columns (table.attrs['parameters'])")
    if table.duplicated(subset=names).any():
        raise ModelUsageError("the runs repeat a parameter combination: not a grid")
    return table.set_index(names).to_xarray()


# ---- optimization ----------------------------------------------------------------------------------
def optimize(model, objective, params: dict, *, method: str = "de+nm", constraints=None, criteria=None,
             seed: int | None = None, options: dict | None = None, workers: int | None = None, scheduler=None,
             progress=True, history: str | Path | None = None, plot: str | Path | None = None, **simulate):
    """Minimise a criterion over parameters within bounds (see `Model.optimize`)."""
    from .runtime.analysis.optimize import OBJECTIVE, Evaluator
    from .runtime.analysis.optimize import optimize as run_optimizer

    if method not in ("de+nm", "gradient"):
        raise ModelUsageError(f"unknown method `{method}`; choose `de+nm` or `gradient`")
    names, bounds = _optimization_bounds(model, params)
    extra = dict(criteria or {})
    if isinstance(objective, str) and objective in extra:
        objective = extra[objective]
    limits = [_constraint(c, extra) for c in (constraints or [])]
    named = model_criteria(model, {OBJECTIVE: objective, **{f"constraint{k}": c.criterion for k, c in
                                                            enumerate(limits)}, **extra})
    settings = model.settings(**simulate)
    bar = _OptimizeProgress() if progress is True and sys.stderr.isatty() else None
    with RunPool(compiled_source(model), settings, named, workers, scheduler, model.system) as pool:
        def run_many(sets):
            records = pool.map(sets)
            if bar is not None:
                bar(records)
            return records
        evaluator = Evaluator(names, bounds, run_many, limits)
        gradient = None
        if method == "gradient":
            gradient = _gradient_function(model, settings, named, names, limits)
        result = run_optimizer(evaluator, method, seed, options=options, value_and_gradient=gradient,
                               parallel=pool.kind != "serial")
    if bar is not None:
        bar.close()
    result.history = _history_table(result.history, names, [c for c in named if c != OBJECTIVE])
    if history is not None:
        result.history.to_csv(history, index=False)
    if plot is not None:
        plot_convergence(result, plot)
    return result


def _optimization_bounds(model, params: dict) -> tuple[list[str], np.ndarray]:
    if not params:
        raise ModelUsageError("give the parameters to optimize with their bounds: params={\"name\": (lo, hi)}")
    check_parameters(model.system, dict.fromkeys(params, 0.0))
    names, rows = [], []
    for name, spec in params.items():
        lo, hi = _bounds(name, spec)
        if lo == hi:
            raise ModelUsageError(f"`{name}`: the bounds ({lo:g}, {hi:g}) leave nothing to optimize")
        names.append(name)
        rows.append((lo, hi))
    return names, np.array(rows, float)


def _constraint(spec, criteria: dict):
    from .runtime.analysis.optimize import Constraint

    if isinstance(spec, Constraint):
        return spec
    if not isinstance(spec, dict) or "criterion" not in spec:
        raise ModelUsageError(f"a constraint is {{'criterion': ..., 'max': ..., 'min': ..., 'weight': ...}}, "
                              f"got {spec!r}")
    unknown = set(spec) - {"criterion", "min", "max", "weight"}
    if unknown:
        raise ModelUsageError(f"a constraint has no key `{sorted(unknown)[0]}` (keys: criterion, min, max, weight)")
    lower, upper = spec.get("min"), spec.get("max")
    if lower is None and upper is None:
        raise ModelUsageError(f"constraint `{spec['criterion']}`: give `min`, `max` or both")
    if lower is not None and upper is not None and lower > upper:
        raise ModelUsageError(f"constraint `{spec['criterion']}`: min {lower:g} is above max {upper:g}")
    text = criteria.get(spec["criterion"], spec["criterion"])
    return Constraint(text, None if lower is None else float(lower), None if upper is None else float(upper),
                      float(spec.get("weight", 1.0)))


def _gradient_function(model, settings, named: dict, names: list[str], limits):
    """params -> (record, gradient of the penalized objective) from one forward-sensitivity run."""
    from .runtime.analysis.optimize import OBJECTIVE
    from .runtime.analysis.sensitivity import criteria_gradients

    for name, item in named.items():
        if not hasattr(item, "value_and_gradient"):
            raise ModelUsageError(f"method `gradient` needs criteria in the vocabulary (text); `{name}` is a "
                                  f"Python function without a gradient")

    def value_and_gradient(params: dict):
        record, grads = criteria_gradients(model.system, settings, params, named, names)
        grad = np.array(grads.get(OBJECTIVE, np.zeros(len(names))), float)
        for k, c in enumerate(limits):
            value, g = record.get(f"constraint{k}", np.nan), grads.get(f"constraint{k}")
            if g is not None and np.isfinite(value):
                violation = (max(0.0, value - c.upper) if c.upper is not None else 0.0) - \
                    (max(0.0, c.lower - value) if c.lower is not None else 0.0)
                grad = grad + 2 * c.weight * violation * np.asarray(g, float)
        return record, grad
    return value_and_gradient


def _history_table(history: list[dict], names: list[str], criteria: list[str]):
    import pandas as pd

    columns = ["evaluation", "phase", *names, "objective", *criteria, "status", "message", "seconds"]
    return pd.DataFrame(history, columns=columns)


class _OptimizeProgress:
    """One line on stderr: evaluations so far and the best objective."""

    def __init__(self):
        self.count, self.best, self.started = 0, np.inf, time.monotonic()

    def __call__(self, records: list[dict]) -> None:
        self.count += len(records)
        values = [r.get("objective", np.nan) for r in records if r.get("status") != "failed"]
        finite = [v for v in values if np.isfinite(v)]
        self.best = min([self.best, *finite])
        sys.stderr.write(f"\roptimize: {self.count} evaluations, best objective {self.best:.6g}, "
                         f"{time.monotonic() - self.started:.1f} s")
        sys.stderr.flush()

    def close(self) -> None:
        sys.stderr.write("\n")


def plot_convergence(result, file=None):
    """Best objective so far against the evaluation number, one colour per phase; to `file` if given."""
    import matplotlib

    if file is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    table = result.history
    figure, axes = plt.subplots(figsize=(7, 4))
    objective = table["objective"].where(table["objective"] < 1e19)
    axes.plot(table["evaluation"], objective.cummin(), color="black", label="best so far")
    for phase, rows in table.groupby("phase", sort=False):
        axes.scatter(rows["evaluation"], objective[rows.index], s=8, label=phase)
    axes.set_yscale("log" if (objective.dropna() > 0).all() else "linear")
    axes.set_xlabel("evaluation")
    axes.set_ylabel("objective")
    axes.set_title(f"{result.method}: best {result.fun:.6g}")
    axes.legend(fontsize="small")
    figure.tight_layout()
    if file is not None:
        figure.savefig(file, dpi=120)
    return figure
