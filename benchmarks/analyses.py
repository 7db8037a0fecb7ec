"""Benchmarks of issue 15: the cost of forward sensitivities, and a 1,000-run sweep in parallel.

    python benchmarks/analyses.py                 # both parts (about 10 minutes on 2 idle cores)
    python benchmarks/analyses.py --runs 200      # a shorter sweep
    python benchmarks/analyses.py --only sensitivity

1. Sensitivity cost: one forward-sensitivity run with respect to 3 parameters against one
   plain simulation of the same model and settings, measured in the same process, best of
   `--repeat`; the ratio is the figure (goal: at most 3).
2. Sweep: `--runs` runs of the damped oscillator (damping and stiffness on a grid), serially,
   on a local process pool of 2 workers and on a 2-worker dask.distributed LocalCluster, in one
   process; the speed-ups are against the serial run measured here (goal: at least 1.6 on 2
   workers), the tables are compared for identity, and the code generator is counted to show
   one compile.

Prints a table and writes `--json` (default benchmarks/analyses_results.json). The load of the
machine (`os.getloadavg`) is printed with the figures: on a shared machine speed-ups fall short
of the core count.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import mphlang  # noqa: E402

SENSITIVITY_CASES = [  # (model file, three parameters, stop time)
    ("models/mechanical/DampedOscillator.mph", ["springDamper.d", "springDamper.c", "mass.m"], 5.0),
    ("models/electrical/RLC.mph", ["r.R", "l.L", "c.C"], 0.02),
    ("models/electromechanical/DCMotorPI.mph", ["controller.k", "emf.k", "rotor.J"], 2.0),
]
COMPARED = ["springDamper.d", "springDamper.c", "ise", "peak", "status", "message"]


def best_of(repeat: int, fn) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def sensitivity_costs(repeat: int) -> list[dict]:
    from mphlang.runtime.analysis.runs import run_once
    from mphlang.runtime.analysis.sensitivity import sensitivities

    rows = []
    for path, params, stop in SENSITIVITY_CASES:
        model = mphlang.load(ROOT / path)
        for solver in ("bdf", "radau"):
            settings = model.settings(stop=stop, solver=solver, rtol=1e-8, points=501)
            system = model.system
            simulation = best_of(repeat, lambda sy=system, s=settings: run_once(sy, s, {}))
            sensitivity = best_of(repeat, lambda sy=system, s=settings, names=params: sensitivities(sy, s, names))
            rows.append({"model": Path(path).stem, "solver": solver, "parameters": len(params),
                         "simulation_s": simulation, "sensitivity_s": sensitivity,
                         "ratio": sensitivity / simulation})
            print(f"  {Path(path).stem:18s} {solver:6s} simulation {simulation:7.3f} s  sensitivities "
                  f"{sensitivity:7.3f} s  ratio {sensitivity / simulation:5.2f}", flush=True)
    return rows


def _count_compiles():
    """Count calls of the code generator from now on (a compile of the model is one call)."""
    from mphlang.compiler import codegen

    counter = {"generate": 0}
    original = codegen.generate

    def counting(*args, **kwargs):
        counter["generate"] += 1
        return original(*args, **kwargs)

    codegen.generate = counting  # the session imports it from the module when it compiles
    return counter


def sweep_speedup(runs: int) -> dict:
    import numpy as np

    counter = _count_compiles()
    os.environ["MPH_CACHE_DIR"] = str(Path(os.environ.get("TMPDIR", "/tmp")) / f"mph-bench-{os.getpid()}")
    model = mphlang.load(ROOT / "models/mechanical/DampedOscillator.mph")
    side = int(np.ceil(np.sqrt(runs)))
    values = {"springDamper.d": list(np.linspace(0.5, 20, side)), "springDamper.c": list(np.linspace(50, 200, side))}
    grid = [dict(zip(values, pair)) for pair in
            [(d, c) for d in values["springDamper.d"] for c in values["springDamper.c"]]][:runs]
    criteria = {"ise": "integral(mass.s^2)", "peak": "max(abs(mass.v))"}
    settings = {"stop": 5.0, "points": 501, "rtol": 1e-6}
    start = time.perf_counter()
    model.compiled  # noqa: B018 - the one compile, timed apart
    compile_s = time.perf_counter() - start
    tables, seconds = {}, {}
    for kind in ("serial", "processes", "dask"):
        start = time.perf_counter()
        if kind == "dask":
            from dask.distributed import Client, LocalCluster

            with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, \
                    Client(cluster) as client:
                started = time.perf_counter()  # the cluster's start-up is not the sweep's
                tables[kind] = model.sweep(grid, criteria, scheduler=client, progress=False, **settings)
                seconds[kind] = time.perf_counter() - started
        else:
            tables[kind] = model.sweep(grid, criteria, workers=1 if kind == "serial" else 2, progress=False,
                                       **settings)
            seconds[kind] = time.perf_counter() - start
        print(f"  {kind:10s} {runs} runs {seconds[kind]:8.2f} s  speed-up {seconds['serial'] / seconds[kind]:5.2f}",
              flush=True)
    identical = all(tables[k][COMPARED].equals(tables["serial"][COMPARED]) for k in ("processes", "dask"))
    return {"runs": runs, "compile_s": compile_s, "compiles": counter["generate"], "seconds": seconds,
            "speedup_processes": seconds["serial"] / seconds["processes"],
            "speedup_dask": seconds["serial"] / seconds["dask"], "identical_tables": identical,
            "failed": int((tables["serial"]["status"] == "failed").sum())}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--only", choices=["sensitivity", "sweep"], default=None)
    parser.add_argument("--json", default=str(ROOT / "benchmarks" / "analyses_results.json"))
    args = parser.parse_args(argv)
    report = {"load_before": os.getloadavg(), "cores": os.cpu_count()}
    print(f"load average {report['load_before'][0]:.1f} on {report['cores']} cores")
    if args.only in (None, "sensitivity"):
        print("sensitivities (3 parameters) against one simulation, rtol 1e-8, 501 points:")
        report["sensitivity"] = sensitivity_costs(args.repeat)
    if args.only in (None, "sweep"):
        print(f"sweep of the damped oscillator, {args.runs} runs:")
        report["sweep"] = sweep_speedup(args.runs)
        sweep = report["sweep"]
        print(f"  compiles: {sweep['compiles']} ({sweep['compile_s']:.2f} s); identical tables: "
              f"{sweep['identical_tables']}; failed runs: {sweep['failed']}")
    report["load_after"] = os.getloadavg()
    print(f"load average after: {report['load_after'][0]:.1f}")
    Path(args.json).write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
