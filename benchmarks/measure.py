"""One benchmark case, measured stage by stage: the worker that `run.py` starts in a subprocess.

`measure_ours(name, n, config, sink)` runs our pipeline on benchmarks/models/<name>.mph at size
n, calling the stage functions directly (so the disk cache is never used) and splitting
`compiler.structure.analyze.analyze` and `compiler.codegen.generate` into their steps.
After every stage the partial record goes to `sink`, so a case killed by its time limit
still reports the stages it finished. `measure_scipy` and `measure_peer` time the baselines.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from common import StageClock, best_of, peak_rss_mb, write_model_for_n

from mphlang.compiler.structure.analyze import STEPS as STRUCTURE_STEPS

COMPILE_STAGES = ["grammar", "parse", "flatten", *STRUCTURE_STEPS, "codegen", "build"]
RUN_STAGES = ["initialization", "simulation"]
ALL_STAGES = COMPILE_STAGES + RUN_STAGES


def structure_steps(flat, clock: StageClock):
    """`analyze(flat)`, each of its steps (`analyze.STEPS`) timed by `clock`: the StructuredDAE."""
    from mphlang.compiler.structure.analyze import analyze

    return analyze(flat, timer=clock.run)


def alias_equations(structured) -> int:
    """Equations left after alias elimination (before index reduction added any)."""
    return structured.selection_context.reduction.n_original_eqs


def generate_source(structured) -> str:
    """The generated module's source (`codegen.generate`, which also loads it once; the separate
    `build` stage below then times loading it again, as a cold `mph simulate` does)."""
    from mphlang.compiler import codegen as cg

    return cg.generate(structured).source


def build_system(source: str, model_name: str):
    """The build part of `codegen.generate`: compile the source and construct the DAESystem."""
    from mphlang.compiler.codegen import load_source

    return load_source(source, model_name)["make_system"](source)


def compile_model(name: str, n: int, clock: StageClock, record: dict, workdir: Path):
    """Parse .. build for benchmarks/models/<name>.mph at size n; the DAESystem."""
    from mphlang.compiler.flatten import flatten
    from mphlang.lang.parser import grammar, parse_file
    from mphlang.library import library_roots

    path = write_model_for_n(name, n, workdir)
    clock.run("grammar", grammar)  # once per process: every `mph` run pays it
    module = clock.run("parse", parse_file, str(path))
    libs = [str(r) for r in library_roots([str(path.parent)])[:-1]]
    flat = clock.run("flatten", flatten, module, None, libs=libs)
    record["equations_flat"] = len(flat.equations)
    record["unknowns_flat"] = len(flat.unknowns())
    structured = structure_steps(flat, clock)
    record["equations_alias"] = alias_equations(structured)
    record["index"] = structured.index
    record["states"] = len(structured.layout.states) if hasattr(structured.layout, "states") else None
    record["blt_blocks"] = len(structured.blocks)
    record["largest_block"] = max((len(b.eqs) for b in structured.blocks), default=0)
    record["torn_blocks"] = len(structured.torn)
    source = clock.run("codegen", generate_source, structured)
    record["source_lines"] = source.count("\n")
    return clock.run("build", build_system, source, flat.name)


def warm_imports() -> None:
    """Import every module the stages use, so that no stage is charged for a first import."""
    import scipy.optimize  # noqa: F401
    import scipy.sparse.linalg  # noqa: F401

    import mphlang.compiler.codegen  # noqa: F401
    import mphlang.compiler.flatten  # noqa: F401
    import mphlang.runtime.bdf  # noqa: F401
    import mphlang.runtime.initialization  # noqa: F401
    import mphlang.runtime.radau  # noqa: F401


def measure_ours(name: str, n: int, config: dict, sink) -> dict:
    """Compile and simulate our model; per-stage seconds and peak RSS; solver statistics; residual time."""
    from mphlang.runtime.simulate import simulate

    warm_imports()
    record = {"model": name, "n": n, "kind": "ours", "status": "running", "stages": {}, "peak_mb": {}}
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["MPH_CACHE_DIR"] = str(Path(tmp) / "cache")  # never reuse generated code

        def flush(stage):
            record["stages"], record["peak_mb"] = dict(clock.seconds), dict(clock.peak_mb)
            record["cpu"] = dict(clock.cpu)
            record["last_stage"] = stage
            sink(record)

        clock = StageClock(on_stage=flush)
        record["baseline_mb"] = clock.baseline_mb
        system = compile_model(name, n, clock, record, Path(tmp))
        record["n_system"] = system.n
        result = clock.run("simulate_call", simulate, system, 0.0, config["stop"], solver=config.get("solver", "bdf"),
                           rtol=config["rtol"], atol=config["atol"], points=config.get("points", 201))
    record["stages"]["initialization"] = result.timings.get("initialize")
    record["stages"]["simulation"] = result.timings.get("integrate")
    record["stages"].pop("simulate_call", None)
    record["status"] = result.status
    record["message"] = result.message[:300]
    record["solver_stats"] = {k: int(v) for k, v in result.stats.items()}
    record["final"] = _final_values(result, config.get("check", []), n)
    record.update(_residual_timing(system, name, n))
    record["peak_mb_total"] = peak_rss_mb()
    sink(record)
    return record


def _final_values(result, names, n) -> dict:
    values = {}
    for template in names:
        var = template.replace("{N}", str(n))
        try:
            values[var] = float(np.asarray(result[var])[-1])
        except (KeyError, IndexError, ValueError):
            values[var] = None
    return values


def _residual_timing(system, name: str, n: int) -> dict:
    """Seconds per call of our residual and Jacobian near the start values, and of the hand-coded residual."""
    from handcoded import HAND_CODED

    rng = np.random.default_rng(0)
    y = np.asarray(system.y0, float) + 0.1 * rng.standard_normal(system.n)
    yp = np.asarray(system.yp0, float) + 0.1 * rng.standard_normal(system.n)
    p = np.asarray(system.p, float)
    u = np.asarray(system.input_defaults, float)
    timing = {"residual_s": best_of(lambda: system.residual(0.0, y, yp, p, u)),
              "jacobian_s": best_of(lambda: system.jacobian(0.0, y, yp, p, u))}
    builder = HAND_CODED.get(name)
    if builder is not None:
        ode = builder(n)
        yh = np.random.default_rng(0).standard_normal(ode.y0.size)
        timing["hand_residual_s"] = best_of(lambda: ode.residual(0.0, yh, yh))
        timing["hand_n"] = int(ode.y0.size)
    return timing


def measure_scipy(name: str, n: int, config: dict, sink) -> dict:
    """scipy solve_ivp BDF and Radau on the hand-coded ODE, with jac_sparsity, same tolerances."""
    from scipy.integrate import solve_ivp

    from handcoded import HAND_CODED

    record = {"model": name, "n": n, "kind": "scipy", "status": "running", "methods": {}}
    ode = HAND_CODED[name](n)
    checked = [c.replace("{N}", str(n)) for c in config.get("check", [])]
    column = next((ode.names.index(c) for c in checked if c in ode.names), len(ode.names) - 1)
    for method in ("BDF", "Radau"):
        start = time.perf_counter()
        sol = solve_ivp(ode.f, (0.0, config["stop"]), ode.y0, method=method, rtol=config["rtol"],
                        atol=config["atol"], jac_sparsity=ode.sparsity, t_eval=np.linspace(0, config["stop"], 201))
        record["methods"][method] = {"seconds": time.perf_counter() - start, "status": int(sol.status),
                                     "nfev": int(sol.nfev), "njev": int(sol.njev), "nlu": int(sol.nlu),
                                     "final": {ode.names[column]: float(sol.y[column, -1])}}
        sink(record)
    record["status"] = "success"
    sink(record)
    return record


def measure_peer(peer: str, name: str, n: int, config: dict, sink) -> dict:
    """A peer compiler on the raw-equation model file: compile and simulate, or n/a with the reason."""
    record = {"model": name, "n": n, "kind": peer, "status": "running"}
    with tempfile.TemporaryDirectory() as tmp:
        path = write_model_for_n(name, n, Path(tmp))
        try:
            record.update(PEERS[peer](path, name, n, config))
            record["status"] = "success" if record.get("simulate_s") is not None else record.get("status", "n/a")
        except Exception as exc:  # a peer's failure is a result to report, not a crash of the suite
            record["status"] = "n/a"
            record["reason"] = f"{type(exc).__name__}: {str(exc).splitlines()[0][:200] if str(exc) else ''}"
    sink(record)
    return record


def _rumoca(path: Path, name: str, n: int, config: dict) -> dict:
    import rumoca

    start = time.perf_counter()
    model = rumoca.Session().load(str(path), model=name)
    compiled = time.perf_counter() - start
    start = time.perf_counter()
    result = model.simulate(t=(0.0, config["stop"]), config=rumoca.SimConfig(rtol=config["rtol"], atol=config["atol"]))
    simulated = time.perf_counter() - start
    final = {}
    for template in config.get("check", []):
        var = template.replace("{N}", str(n))
        final[var] = float(np.asarray(result[var])[-1]) if var in result else None
    return {"compile_s": compiled, "simulate_s": simulated, "final": final, "version": rumoca.version()}


def _pymoca(path: Path, name: str, n: int, config: dict) -> dict:
    import pymoca
    from pymoca.backends.casadi.api import transfer_model

    folder = path.parent / "mo"
    folder.mkdir()
    (folder / f"{name}.mo").write_text(path.read_text())
    start = time.perf_counter()
    transfer_model(str(folder), name, {"replace_constant_values": True, "replace_parameter_values": True,
                                       "expand_vectors": True, "cache": False})
    return {"compile_s": time.perf_counter() - start, "simulate_s": None, "status": "n/a",
            "version": pymoca.__version__,
            "reason": "simulation n/a: pymoca gives an implicit residual F(t, x, x', z) without index "
                      "reduction; CasADi's IDAS interface takes only the semi-explicit index-1 form"}


PEERS = {"rumoca": _rumoca, "pymoca": _pymoca}
