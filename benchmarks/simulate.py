"""Simulation of the mass chain against scipy on the hand-coded ODE, at equal accuracy (issue 5).

    python benchmarks/simulate.py [--sizes 10,100,1000] [--case-timeout 300] [--json OUT]

For every N: our compile (once) and simulation with BDF and with Radau IIA, 0-10 s at
rtol 1e-6 (atol 1e-8); scipy solve_ivp BDF and Radau on the hand-coded ODE with
jac_sparsity, same tolerances and output grid. Both are measured against a tight reference,
the exact solution of the linear ODE y' = A y + b on the grid (one expm(A dt), then the
recurrence y_{k+1} = y_ss + E (y_k - y_ss)), for N <= 2000; beyond, scipy Radau at rtol 1e-10.
The error is max over the grid and all masses of |s - s_ref|, relative to max |s_ref|.
Also: seconds per call of our residual against the hand-vectorised numpy residual, and the
compile time of a second `mph simulate` of the unchanged model (disk cache; goal < 0.1 s).
Goals (issue 5): simulation <= 1.0x scipy for N >= 100 (<= 1.2x below); residual <= 1.5x numpy
for N >= 1000.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import best_of, subprocess_env, write_model_for_n  # noqa: E402
from handcoded import mass_chain  # noqa: E402

STOP, RTOL, ATOL, POINTS = 10.0, 1e-6, 1e-8, 201
EXACT_LIMIT = 2000  # largest N whose reference is the dense expm solution


def reference_positions(n: int, grid: np.ndarray) -> np.ndarray:
    """Mass positions (n x len(grid)) of the exact solution, or of scipy Radau at rtol 1e-10 for large N."""
    ode = mass_chain(n)
    if n <= EXACT_LIMIT:
        import scipy.linalg as la

        a = ode.matrix.toarray()
        y_ss = -np.linalg.solve(a, ode.forcing)
        step = la.expm(a * (grid[1] - grid[0]))
        out = np.empty((2 * n, len(grid)))
        deviation = ode.y0 - y_ss
        for k in range(len(grid)):
            out[:, k] = y_ss + deviation
            deviation = step @ deviation
        return out[:n]
    from scipy.integrate import solve_ivp

    sol = solve_ivp(ode.f, (0, STOP), ode.y0, method="Radau", rtol=1e-10, atol=1e-12,
                    jac=lambda t, y: ode.matrix, t_eval=grid)
    return sol.y[:n]


REPEAT = 3
"""Runs of each simulation; the fastest counts (the others absorb load from other processes)."""


def timed_best(run):
    """(seconds of the fastest of REPEAT calls of run(), its result); one call when a run takes over 5 s."""
    best, result = float("inf"), None
    for _ in range(REPEAT):
        start = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - start)
        if best > 5.0:
            break
    return best, result


def relative_error(positions: np.ndarray, reference: np.ndarray) -> float:
    return float(np.max(np.abs(positions - reference)) / np.max(np.abs(reference)))


def ours(n: int, workdir: Path, grid: np.ndarray, reference: np.ndarray) -> dict:
    """Compile once, simulate with BDF and Radau; seconds, statistics and error of each."""
    import mphlang
    from mphlang.runtime.simulate import simulate

    path = write_model_for_n("MassChain", n, workdir)
    start = time.perf_counter()
    system = mphlang.load(path).system
    record = {"compile_s": time.perf_counter() - start, "n_system": system.n}
    names = [f"mass[{i + 1}].s" for i in range(n)]
    for solver in ("bdf", "radau"):
        seconds, result = timed_best(lambda solver=solver: simulate(system, 0.0, STOP, solver=solver, rtol=RTOL, atol=ATOL,
                                                      points=POINTS))
        positions = np.array([result[name] for name in names])
        record[solver] = {"seconds": seconds, "integrate_s": result.timings.get("integrate"),
                          "status": result.status, "stats": dict(result.stats),
                          "error": relative_error(positions, reference) if result.status == "success" else None}
    rng = np.random.default_rng(0)
    y, yp = system.y0 + 0.1 * rng.standard_normal(system.n), system.yp0 + 0.1 * rng.standard_normal(system.n)
    record["residual_s"] = best_of(lambda: system.residual(0.0, y, yp, system.p, system.input_defaults))
    return record


def scipy_runs(n: int, grid: np.ndarray, reference: np.ndarray) -> dict:
    from scipy.integrate import solve_ivp

    ode = mass_chain(n)
    record = {}
    for method in ("BDF", "Radau"):
        seconds, sol = timed_best(lambda method=method: solve_ivp(ode.f, (0.0, STOP), ode.y0, method=method, rtol=RTOL,
                                                    atol=ATOL, jac_sparsity=ode.sparsity, t_eval=grid))
        record[method] = {"seconds": seconds, "nfev": int(sol.nfev), "njev": int(sol.njev),
                          "nlu": int(sol.nlu), "error": relative_error(sol.y[:n], reference)}
    y = np.random.default_rng(0).standard_normal(2 * n)
    record["hand_residual_s"] = best_of(lambda: ode.residual(0.0, y, y))
    return record


COMPILE_TIMINGS = ("cache", "load", "parse", "flatten", "structure", "codegen")
"""Keys of SimulationResult.timings that are compilation (the rest is initialization and integration)."""
SECOND_RUN = (
    "import json, sys, time, mphlang\n"
    "start = time.perf_counter()\n"
    "r = mphlang.load(sys.argv[1]).simulate(stop=0.1)\n"
    "print(json.dumps({'timings': r.timings, 'wall': time.perf_counter() - start}))\n")


def second_run_compile(n: int, workdir: Path) -> dict:
    """Load and simulate twice in fresh processes sharing one disk cache: the compile seconds of each.

    This is what `mph simulate` does; its printed "compile" figure is not used because it
    also counts initialization and integration (mphlang/cli.py sums every timing but `simulate`).
    """
    path = write_model_for_n("MassChain", n, workdir)
    env = subprocess_env(MPH_CACHE_DIR=str(workdir / "cache"))
    runs = []
    for _ in range(2):
        proc = subprocess.run([sys.executable, "-c", SECOND_RUN, str(path)], capture_output=True, text=True,
                              env=env, check=True)
        timings = json.loads(proc.stdout.strip().splitlines()[-1])["timings"]
        runs.append(sum(v for k, v in timings.items() if k in COMPILE_TIMINGS))
    return {"first_compile_s": runs[0], "second_compile_s": runs[1]}


def worker(n: int, out: str) -> None:
    grid = np.linspace(0.0, STOP, POINTS)
    reference = reference_positions(n, grid)
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["MPH_CACHE_DIR"] = str(Path(tmp) / "cache")
        record = {"n": n, "scipy": scipy_runs(n, grid, reference)}
        Path(out).write_text(json.dumps(record))
        record["ours"] = ours(n, Path(tmp), grid, reference)
        Path(out).write_text(json.dumps(record))
    with tempfile.TemporaryDirectory() as tmp:
        record["cache"] = second_run_compile(n, Path(tmp))
    record["status"] = "success"
    Path(out).write_text(json.dumps(record))


def run_case(n: int, timeout: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "case.json")
        try:
            proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", str(n), out],
                                  capture_output=True, text=True, timeout=timeout, env=subprocess_env())
            status = "success" if proc.returncode == 0 else "error: " + (proc.stderr.strip().splitlines() or ["?"])[-1]
        except subprocess.TimeoutExpired:
            status = f"timeout after {timeout:.0f} s"
        record = json.loads(Path(out).read_text()) if os.path.exists(out) else {"n": n}
    record["status"] = status
    return record


def _fmt(value, digits=3) -> str:
    return "–" if value is None else f"{value:.{digits}g}"


def table(records: list[dict]) -> str:
    lines = [f"Mass chain, 0-{STOP:g} s, rtol {RTOL:g}, atol {ATOL:g}, {POINTS} output points; error = max |s - s_ref| / "
             "max |s_ref| over grid and masses.", "",
             "| N | ours BDF s (err) | ours Radau s (err) | scipy BDF s (err) | scipy Radau s (err) | BDF ratio | "
             "Radau ratio | residual µs ours / numpy (ratio) | compile s | 2nd mph simulate compile s | status |",
             "|" + "---|" * 11]
    for r in records:
        o, s, c = r.get("ours", {}), r.get("scipy", {}), r.get("cache", {})
        cells = []
        for part, key in ((o, "bdf"), (o, "radau"), (s, "BDF"), (s, "Radau")):
            run = part.get(key, {})
            cells.append(f"{_fmt(run.get('seconds'))} ({_fmt(run.get('error'), 2)})")
        ratios = [_fmt(o[k]["seconds"] / s[m]["seconds"], 2) if k in o and m in s else "–"
                  for k, m in (("bdf", "BDF"), ("radau", "Radau"))]
        res, hand = o.get("residual_s"), s.get("hand_residual_s")
        residual = f"{_fmt(res * 1e6 if res else None)} / {_fmt(hand * 1e6 if hand else None)}" + (
            f" ({res / hand:.2g})" if res and hand else "")
        lines.append(f"| {r['n']} | " + " | ".join(cells) + f" | {ratios[0]} | {ratios[1]} | {residual} | "
                     f"{_fmt(o.get('compile_s'))} | {_fmt(c.get('second_compile_s'))} | {r['status']} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10,100,1000,10000")
    parser.add_argument("--case-timeout", type=float, default=300.0)
    parser.add_argument("--json", default="")
    parser.add_argument("--worker", nargs=2, metavar=("N", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(int(args.worker[0]), args.worker[1])
        return 0
    records = []
    for n in (int(s) for s in args.sizes.split(",")):
        records.append(run_case(n, args.case_timeout))
        print(f"N={n}: {records[-1]['status']}", flush=True)
        if records[-1]["status"] != "success":
            break
    print(table(records))
    if args.json:
        Path(args.json).write_text(json.dumps(records, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
