"""`Model`: one model file and class, compiled lazily stage by stage.

Each stage's output is computed once and kept: `flat` (FlatModel),
`structured` (StructuredDAE), `compiled` (CompiledModel). Simulation uses
the disk cache of generated code, so a model whose sources did not change
is not compiled again; parameter changes never recompile (parameters are
inputs of the generated code).
"""

from __future__ import annotations

import time

import numpy as np
from functools import cached_property
from pathlib import Path

from . import cache
from .compiler.compiled import CompiledModel, load_source
from .library import library_roots, package_file
from .runtime.simulate import simulate as run_simulation

# The compiler's stages (parser, flatten, analyze, codegen) are imported where they are
# first needed: a model found in the cache runs without loading symengine, sympy or lark.


class ModelUsageError(ValueError):
    """A request the model cannot serve: an unknown parameter or input name, a bad value."""


def _discrete_at_end(system, p: np.ndarray, result) -> np.ndarray:
    """p with the discrete variables (the slice `system.discrete`) at their values at the end of `result`."""
    d0, d1 = system.discrete
    p = np.array(p, float)
    for k, name in enumerate(system.param_names[d0:d1]):
        if name in result:
            p[d0 + k] = result[name][-1]
    return p


def _check_names(given: dict | None, known: list[str], what: str) -> None:
    import difflib

    for name in given or {}:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=3)
            hint = f"; did you mean {', '.join(f'`{c}`' for c in close)}?" if close else ""
            listing = "" if hint or not known else f" (the model has: {', '.join(known[:12])})"
            raise ModelUsageError(f"the model has no {what} `{name}`{hint}{listing}")


def _check_settings(system, t0: float, t1: float, interval, points, rtol: float, atol: float) -> None:
    """Refuse settings that cannot be simulated, before anything is integrated or allocated."""
    from .compiler.experiment import result_bytes_problem, settings_problems

    problems = [message for _, message in settings_problems(t0, t1, interval, points, rtol)]
    if not atol >= 0:
        problems.append(f"the absolute tolerance must not be negative, not {atol:g}")
    if not problems:
        problems += result_bytes_problem(system, t0, t1, interval, points)
    if problems:
        raise ModelUsageError("; ".join(problems))


def check_parameters(system, given) -> None:
    """ModelUsageError for a name that is no parameter, a structural one, or one computed from others.

    A structural parameter's value was built into the model while flattening (an array size,
    an `if` condition): a new value needs a new compile, so silently running the old model
    would be wrong. A parameter bound to others (`R2 = 2*R1`) is recomputed from them before
    every run, so a value given for it would be overwritten.
    """
    _check_names(given, system.param_names, "parameter")
    for name in given or {}:
        why = system.structural_params.get(name)
        if why is not None:
            raise ModelUsageError(f"`{name}` is a structural parameter (its value fixes {why} while flattening): "
                                  f"a new value needs a new compile; change it in the model file")
    dependent = dependent_parameters(system, given)
    if dependent:
        raise ModelUsageError(f"`{dependent[0]}` is computed from other parameters (its binding); "
                              f"set those instead")


def dependent_parameters(system, names) -> list[str]:
    """Those of `names` that `param_update` recomputes from other parameters (bound parameters)."""
    if system.param_update is None:
        return []
    index = {name: i for i, name in enumerate(system.param_names)}
    base = np.asarray(system.param_update(np.array(system.p, float)), float)
    found = []
    for name in names or ():
        k = index[name]
        probe = base.copy()
        probe[k] = base[k] + 1.0 + abs(base[k])  # a value the binding would not give back
        if np.asarray(system.param_update(probe), float)[k] != probe[k]:
            found.append(name)
    return found


class Model:
    """A model class in a `.mph` file, with its compiled stages."""

    def __init__(self, path: str | Path | None, model: str | None = None, libs: list[str] | None = None,
                 modifiers: dict[str, float] | None = None):
        self.path = Path(path) if path is not None else None
        self.model_name = model
        self.libs = list(libs or [])
        self.source_file = _source_file(self.path)
        """The file to parse: `path`, a library folder's `package.mph|.mo`, or None (the model is `-m`)."""
        home = [str(self.path.resolve().parent)] if self.path is not None else []
        self.roots = library_roots(self.libs + home)
        self.timings: dict[str, float] = {}
        self.modifiers = dict(modifiers or {})
        """Structural parameters set to other values than the file's (`structure.py`)."""
        self._variants: dict[tuple, Model] = {}

    def _timed(self, stage: str, fn, *args):
        start = time.perf_counter()
        value = fn(*args)
        self.timings[stage] = self.timings.get(stage, 0.0) + time.perf_counter() - start
        return value

    @cached_property
    def module(self):
        """The parsed file (`lang.ast.Module`), None when the model is named by `-m` alone."""
        if self.source_file is None:
            return None
        from .lang.parser import parse_file

        return self._timed("parse", parse_file, str(self.source_file))

    @cached_property
    def flat(self):
        """The flat model (`compiler.flat.FlatModel`); `print(model.flat)` shows it."""
        from .compiler.flatten import flatten

        modules = [self.module] if self.module is not None else []
        return self._timed("flatten", lambda: flatten(modules, self.model_name, libs=self._lib_dirs(),
                                                      modifiers=self.modifiers or None))

    def _lib_dirs(self) -> list[str]:
        return [str(r) for r in self.roots[:-1]]

    @cached_property
    def structured(self):
        """The index-1 system with its structural analysis (`StructuredDAE`)."""
        from .compiler.structure.analyze import analyze

        return self._timed("structure", analyze, self.flat)

    @cached_property
    def compiled(self) -> CompiledModel:
        """Generated code and DAESystem, from the disk cache when the sources are unchanged."""
        key = self._cache_key()
        source = cache.load(key)
        if source is not None:
            namespace = self._timed("load", cache.load_namespace, key, source) or \
                self._timed("load", load_source, source, self.display_name)
            return CompiledModel(source, namespace["make_system"](source), None)
        from .compiler.codegen import generate

        compiled = self._timed("codegen", generate, self.structured)
        cache.store(key, compiled.source, {"structural": list(self.flat.structural)}, self.flat.sources)
        return compiled

    def _cache_key(self) -> str:
        return self._timed("cache", cache.model_key, self.source_file, self.model_name, self.roots, self.modifiers)

    def structural_parameters(self) -> list[str]:
        """Parameters whose values shape the model (sizes, `for` ranges, `if` conditions): setting
        one in `simulate(params=...)` compiles the model with the new value (through the cache)."""
        if "flat" not in self.__dict__:
            facts = cache.load_facts(self._cache_key())
            if facts is not None and isinstance(facts.get("structural"), list):
                return list(facts["structural"])
        return list(self.flat.structural)

    def _for_params(self, params: dict | None) -> tuple["Model", dict | None]:
        """(the model to run, the remaining params): a new value of a structural parameter selects
        the model compiled with it (`structure_variant`); the others stay run-time parameters."""
        from .structure import structure_variant

        return structure_variant(self, params)

    @property
    def system(self):
        """The `runtime.system.DAESystem` the solvers integrate."""
        return self.compiled.system

    def simulate(self, start: float | None = None, stop: float | None = None, *, interval=None,
                 points=None, solver: str = "bdf", rtol: float | None = None, atol: float | None = None,
                 params: dict | None = None, inputs: dict | None = None, progress=None):
        """Integrate from `start` to `stop` (defaults from the experiment annotation).

        Returns a `runtime.result.SimulationResult`; a failure is its status
        and message, with the results up to the failure kept. `progress`, when
        given, is called as progress(t) with the time the solver is working at
        (once per residual evaluation, so it must be cheap).
        """
        before = dict(self.timings)  # compile stages already paid for by an earlier call count 0 now
        _check_names(params, self.system.param_names, "parameter")
        model, params = self._for_params(params)
        if model is not self:
            return model.simulate(start, stop, interval=interval, points=points, solver=solver, rtol=rtol,
                                  atol=atol, params=params, inputs=inputs, progress=progress)
        system = self.system if progress is None else _reporting(self.system, progress)
        s = self.settings(start, stop, interval=interval, points=points, solver=solver, rtol=rtol, atol=atol,
                          params=params, inputs=inputs)
        started = time.perf_counter()
        result = run_simulation(system, s.t0, s.t1, solver=s.solver, rtol=s.rtol, atol=s.atol, interval=s.interval,
                                points=s.points, params=s.params, inputs=s.inputs, simplified=system.simplified)
        self.timings["simulate"] = time.perf_counter() - started
        result.timings.update({stage: seconds - before.get(stage, 0.0) for stage, seconds in self.timings.items()})
        return result

    def settings(self, start: float | None = None, stop: float | None = None, *, interval=None, points=None,
                 solver: str = "bdf", rtol: float | None = None, atol: float | None = None,
                 params: dict | None = None, inputs: dict | None = None):
        """The simulation settings (`runtime.analysis.runs.RunSettings`) with the experiment's defaults;
        ModelUsageError for an unknown, structural or bound parameter or an unknown input."""
        from .runtime.analysis.settings import RunSettings
        from .runtime.simulate import solver_class

        system = self.system
        check_parameters(system, params)
        _check_names(inputs, system.input_names, "input")
        try:
            solver_class(solver)
        except ValueError as exc:
            raise ModelUsageError(str(exc)) from None
        experiment = system.experiment
        t0 = experiment.get("StartTime", 0.0) if start is None else start
        t1 = experiment.get("StopTime", 1.0) if stop is None else stop
        if interval is None and points is None and "Interval" in experiment:
            interval = experiment["Interval"]
        rtol = experiment.get("Tolerance", 1e-6) if rtol is None else rtol
        atol = rtol * 1e-2 if atol is None else atol
        _check_settings(system, t0, t1, interval, points, rtol, atol)
        return RunSettings(float(t0), float(t1), solver, float(rtol), float(atol), interval, points,
                           dict(params or {}), dict(inputs or {}))

    def linearize(self, t: float = 0.0, params: dict | None = None, inputs: dict | None = None,
                  outputs: list[str] | None = None):
        """A, B, C, D about the state at time `t` (inputs: top-level `input`s; outputs: `output`s,
        or the variables named in `outputs`). The result gives `bode()`, `nyquist()`, `step()`,
        `poles()`, `zeros()`, `to_scipy()` and `to_control()`.

        For `t` after the start time the model is simulated to `t` first; the
        point is then made consistent with the states held.
        """
        from dataclasses import replace

        from .runtime.analysis.linearize import linearize
        from .runtime.events import EventError, initial_event, initialize_consistently
        from .runtime.initialization import InitializationError
        from .runtime.simulate import input_function, resolve_params

        _check_names(params, self.system.param_names, "parameter")
        model, params = self._for_params(params)
        if model is not self:
            return model.linearize(t, params=params, inputs=inputs)
        system = self.system
        check_parameters(system, params)
        _check_names(inputs, system.input_names, "input")
        t0 = system.experiment.get("StartTime", 0.0)
        p = resolve_params(system, params)
        u = input_function(system, inputs)
        point = system
        if t > t0:
            result = run_simulation(system, t0, t, params=params, inputs=inputs, points=2,
                                    simplified=system.simplified)
            if result.status == "failed":
                raise ModelUsageError(f"cannot linearize at t = {t}: {result.message}")
            y_end = [result[name][-1] for name in system.names]
            point = replace(system, y0=np.array(y_end), fixed=np.array(system.differential),
                            init_residual=None, init_jacobian=None, start_values=None)
            p = _discrete_at_end(system, p, result)
        t_point = max(t, t0)
        try:
            # the simplified system matches `point` only when no states were fixed from a run
            simplified = system.simplified if point is system else None
            # The relations (which branch of each `if` acts) are held in p: they must be the
            # ones the consistent point makes true, as a simulation starting there would take.
            y, yp, p = initialize_consistently(point, t_point, p, u(t_point), simplified=simplified)
            if point is system:
                y, yp, p, _ = initial_event(system, t_point, t_point, y, yp, p, u)
        except (InitializationError, EventError) as exc:
            raise ModelUsageError(f"cannot linearize at t = {t}: {exc}") from None
        if outputs is not None:
            from .analyses import variable_names

            _check_names(dict.fromkeys(outputs), variable_names(system), "variable")
        chosen = list(system.output_signals) if outputs is None else list(outputs)
        return linearize(system, t_point, y, yp, p, u(t_point), chosen)

    def sweep(self, values, criteria=None, *, design: str = "grid", samples: int | None = None,
              seed: int | None = None, workers: int | None = None, scheduler=None, progress=True, **simulate):
        """A parameter study on one compile: a pandas table, one row per run.

        `values` maps parameter names to lists (design "grid": every combination; "zip": the
        lists side by side) or to (lo, hi) bounds (design "lhs": `samples` points of a Latin
        hypercube, `seed` for reproducibility); a list of dicts or a DataFrame gives the runs
        themselves. `criteria` maps names to criterion texts (`mphlang.criteria`) or callables
        f(result) -> float. Runs go to a process pool of `workers` (default: every core; 1 runs
        here) or to a Dask cluster (`scheduler`: an address or a `dask.distributed.Client`).
        The table has a column per parameter and criterion, then `status`, `message` (why a
        run failed; it never stops the study) and `seconds`. `simulate` takes the arguments of
        `simulate` (start, stop, solver, rtol, params, inputs, ...). `mphlang.analyses.to_xarray`
        turns a grid into an xarray Dataset.
        """
        from .analyses import sweep

        return sweep(self, values, criteria, design=design, samples=samples, seed=seed, workers=workers,
                     scheduler=scheduler, progress=progress, **simulate)

    def optimize(self, objective, params: dict, *, method: str = "de+nm", constraints=None, criteria=None,
                 seed: int | None = None, options: dict | None = None, workers: int | None = None,
                 scheduler=None, progress=True, history=None, plot=None, fixed: dict | None = None, **simulate):
        """Minimise `objective` (a criterion text, a name in `criteria`, or a callable f(result))
        over `params` = {name: (lo, hi)}.

        method "de+nm": differential evolution with the population run in parallel (`workers`,
        `scheduler` as in `sweep`), then Nelder-Mead from the best few designs; "gradient":
        L-BFGS-B with exact gradients from forward sensitivities. `constraints` are
        [{"criterion": ..., "max": ..., "min": ..., "weight": ...}] penalties; `seed` makes the
        search reproducible; `options`: maxiter, popsize, polish (Nelder-Mead starts), tol, x0.
        Returns an `OptimizationResult` (x, fun, criteria, history as a pandas table); `history`
        and `plot` name files for the history CSV and the convergence plot. `fixed` gives other
        parameters' values for every run; `simulate` the arguments of `simulate`.
        """
        from .analyses import optimize

        if fixed:
            simulate["params"] = dict(fixed)
        return optimize(self, objective, params, method=method, constraints=constraints, criteria=criteria,
                        seed=seed, options=options, workers=workers, scheduler=scheduler, progress=progress,
                        history=history, plot=plot, **simulate)

    def sensitivities(self, params: list[str], outputs: list[str] | None = None, fixed: dict | None = None,
                      **simulate):
        """d(output)/d(parameter) along the trajectory by forward sensitivities (staggered corrector,
        exact Jacobians and dF/dp; either solver). `simulate` takes the arguments of `simulate`.

        Returns `runtime.analysis.sensitivity.Sensitivities`: `sens["c.v", "r.R"]` is a trajectory,
        `sens.gradient("c.v")` all of them, `sens.result` the simulation; a criterion's gradient is
        `mphlang.criteria.parse("max(c.v)").value_and_gradient(sens)`. `fixed` gives parameter
        values for the run (the point at which the derivatives are taken).
        """
        from .analyses import variable_names
        from .runtime.analysis.sensitivity import sensitivities

        names = [params] if isinstance(params, str) else list(params or [])
        if not names:
            raise ModelUsageError("give the parameters to differentiate by: params=[\"name\", ...]")
        check_parameters(self.system, dict.fromkeys(names, 0.0))
        known = variable_names(self.system)
        _check_names(dict.fromkeys(outputs or []), known, "variable")
        sens = sensitivities(self.system, self.settings(params=fixed, **simulate), names)
        for name in outputs or []:
            sens.gradient(name)
        return sens

    def steady_state(self, inputs: dict | None = None, params: dict | None = None, t: float | None = None):
        """The equilibrium der(x) = 0 for constant inputs: a dict of every variable's value.

        Newton on F(t, y, 0) = 0 from the initial point, then, if that fails, homotopy from
        the state reached by simulating (`runtime.analysis.frequency.steady_state`).
        """
        from .runtime.analysis.frequency import SteadyStateError, steady_state

        system = self.system
        check_parameters(system, params)
        _check_names(inputs, system.input_names, "input")
        for name, value in (inputs or {}).items():
            if callable(value) or isinstance(value, (tuple, list)):
                raise ModelUsageError(f"input `{name}`: a steady state needs constant inputs")
        settings = self.settings(params=params, inputs=inputs)
        try:
            return steady_state(system, settings, t)
        except SteadyStateError as exc:
            raise ModelUsageError(str(exc)) from None

    def check(self):
        """The structural report of `mph check`: a dict (the JSON schema in the README) that prints as text."""
        from .report import CheckReport, check_report

        return CheckReport(check_report(self.flat, self.structured))

    def explain(self, name: str) -> str:
        """Why `name` is what it is (state, algebraic, dummy derivative, alias), its equation and BLT block."""
        from .report import explain

        return explain(self.flat, self.structured, name)

    @property
    def display_name(self) -> str:
        """The model's name for file names and messages: `-m`'s last part, else the file's stem."""
        if self.model_name:
            return self.model_name.rsplit(".", 1)[-1]
        return self.path.stem if self.path is not None else "model"

    def __repr__(self) -> str:
        return f"Model({str(self.path) if self.path is not None else None!r}, {self.model_name!r})"

    def _repr_markdown_(self) -> str:
        """A notebook summary: name, description, counts and experiment."""
        flat = self.flat
        rows = [("file", f"`{self.path}`"), ("equations", len(flat.equations)),
                ("unknowns", len(flat.unknowns())), ("parameters", len(flat.parameters())),
                ("inputs", ", ".join(f"`{v.name}`" for v in flat.inputs()) or "none")]
        rows += [(key, f"{value:g}") for key, value in flat.experiment.items()]
        table = "\n".join(f"| {key} | {value} |" for key, value in rows)
        head = f"**{flat.name}**" + (f": {flat.description}" if flat.description else "")
        return f"{head}\n\n| | |\n|---|---|\n{table}\n"


def _reporting(system, progress):
    """`system` whose residual first calls `progress(t)` (with state sets: the generated residual,
    so every choice of the runtime reports)."""
    from dataclasses import replace

    from .runtime.stateselect import realise

    def reporting(residual):
        def residual_reporting(t, y, yp, p, u):
            progress(t)
            return residual(t, y, yp, p, u)
        return residual_reporting

    if system.core is not None:
        return realise(system, system.selection, replace(system.core, residual=reporting(system.core.residual)))
    return replace(system, residual=reporting(system.residual))


def _source_file(path: Path | None) -> Path | None:
    """The file a model path stands for: the file itself, or the `package.mph|.mo` of a library folder."""
    if path is None or not path.is_dir():
        return path
    found = package_file(path)
    if found is None:
        raise ModelUsageError(f"{path} is a folder without package.mph or package.mo (not a library)")
    return found


def load(path: str | Path | None, model: str | None = None, libs: list[str] | None = None) -> Model:
    """Open a model: `load("models/electrical/RLC.mph")`, `load(path, "Pkg.Model", libs=[...])`.

    `path` may be a `.mph`/`.mo` file, a library folder (with `package.mph` or
    `package.mo`) or None, when `model` is a full name found in `libs`, `MPHPATH`,
    `MODELICAPATH` or the bundled library.
    """
    if path is None and not model:
        raise ModelUsageError("name the model: give a file, or a full class name with `model`")
    return Model(path, model, libs)
