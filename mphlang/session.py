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
from .library import library_roots
from .runtime.simulate import simulate as run_simulation

# The compiler's stages (parser, flatten, analyze, codegen) are imported where they are
# first needed: a model found in the cache runs without loading symengine, sympy or lark.


class ModelUsageError(ValueError):
    """A request the model cannot serve: an unknown parameter or input name, a bad value."""


def _check_names(given: dict | None, known: list[str], what: str) -> None:
    import difflib

    for name in given or {}:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=3)
            hint = f"; did you mean {', '.join(f'`{c}`' for c in close)}?" if close else ""
            listing = "" if hint or not known else f" (the model has: {', '.join(known[:12])})"
            raise ModelUsageError(f"the model has no {what} `{name}`{hint}{listing}")


class Model:
    """A model class in a `.mph` file, with its compiled stages."""

    def __init__(self, path: str | Path, model: str | None = None, libs: list[str] | None = None):
        self.path = Path(path)
        self.model_name = model
        self.libs = list(libs or [])
        self.roots = library_roots(self.libs + [str(self.path.resolve().parent)])
        self.timings: dict[str, float] = {}

    def _timed(self, stage: str, fn, *args):
        start = time.perf_counter()
        value = fn(*args)
        self.timings[stage] = self.timings.get(stage, 0.0) + time.perf_counter() - start
        return value

    @cached_property
    def module(self):
        """The parsed file (`lang.ast.Module`)."""
        from .lang.parser import parse_file

        return self._timed("parse", parse_file, str(self.path))

    @cached_property
    def flat(self):
        """The flat model (`compiler.flat.FlatModel`); `print(model.flat)` shows it."""
        from .compiler.flatten import flatten

        return self._timed("flatten", lambda: flatten(self.module, self.model_name, libs=self._lib_dirs()))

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
        key = self._timed("cache", cache.model_key, self.path, self.model_name, self.roots)
        source = cache.load(key)
        if source is not None:
            namespace = self._timed("load", cache.load_namespace, key, source) or \
                self._timed("load", load_source, source, self.model_name or self.path.stem)
            return CompiledModel(source, namespace["make_system"](source), None)
        from .compiler.codegen import generate

        compiled = self._timed("codegen", generate, self.structured)
        cache.store(key, compiled.source)
        return compiled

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
        system = self.system if progress is None else _reporting(self.system, progress)
        _check_names(params, system.param_names, "parameter")
        _check_names(inputs, system.input_names, "input")
        experiment = system.experiment
        t0 = experiment.get("StartTime", 0.0) if start is None else start
        t1 = experiment.get("StopTime", 1.0) if stop is None else stop
        if interval is None and points is None and "Interval" in experiment:
            interval = experiment["Interval"]
        rtol = experiment.get("Tolerance", 1e-6) if rtol is None else rtol
        atol = rtol * 1e-2 if atol is None else atol
        started = time.perf_counter()
        result = run_simulation(system, t0, t1, solver=solver, rtol=rtol, atol=atol, interval=interval,
                                points=points, params=params, inputs=inputs, simplified=system.simplified)
        self.timings["simulate"] = time.perf_counter() - started
        result.timings.update({stage: seconds - before.get(stage, 0.0) for stage, seconds in self.timings.items()})
        return result

    def linearize(self, t: float = 0.0, params: dict | None = None, inputs: dict | None = None):
        """A, B, C, D about the state at time `t` (inputs: top-level `input`s; outputs: `output`s).

        For `t` after the start time the model is simulated to `t` first; the
        point is then made consistent with the states held.
        """
        from dataclasses import replace

        from .runtime.analysis.linearize import linearize
        from .runtime.initialization import InitializationError, initialize
        from .runtime.simulate import input_function, resolve_params

        system = self.system
        _check_names(params, system.param_names, "parameter")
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
        try:
            # the simplified system matches `point` only when no states were fixed from a run
            simplified = system.simplified if point is system else None
            y, yp = initialize(point, max(t, t0), p, u(max(t, t0)), simplified=simplified)
        except InitializationError as exc:
            raise ModelUsageError(f"cannot linearize at t = {t}: {exc}") from None
        return linearize(system, max(t, t0), y, yp, p, u(max(t, t0)), list(system.output_signals))

    def check(self):
        """The structural report of `mph check`: a dict (the JSON schema in the README) that prints as text."""
        from .report import CheckReport, check_report

        return CheckReport(check_report(self.flat, self.structured))

    def explain(self, name: str) -> str:
        """Why `name` is what it is (state, algebraic, dummy derivative, alias), its equation and BLT block."""
        from .report import explain

        return explain(self.flat, self.structured, name)

    def __repr__(self) -> str:
        return f"Model({str(self.path)!r}, {self.model_name!r})"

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


def load(path: str | Path, model: str | None = None, libs: list[str] | None = None) -> Model:
    """Open a model: `load("models/electrical/RLC.mph")` or `load(path, "Pkg.Model", libs=[...])`."""
    return Model(path, model, libs)
