"""Solver overhead on the mass chain: our BDF and Radau on a hand-written 2N DAESystem against scipy (issue 5).

    python benchmarks/solver_overhead.py [--sizes 10,100,1000] [--repeat 3] [--profile bdf|radau --size N]

The system is benchmarks/handcoded.py's mass chain (m = 0.5, c = 1000, d = 20, F = 10)
written as the implicit DAE the compiler will produce, with the 2N states as unknowns:

    F = [s' - v;  m v' - (f_{i+1} - f_i)],   f_i = c (s_i - s_{i-1}) + d (v_i - v_{i-1}),  f_{N+1} = F,

with a vectorised numpy residual and constant Jacobians in fixed patterns. It isolates the
solvers (runtime/bdf.py, radau.py, base.py, common.py, loop.py) from the compiler. scipy's
solve_ivp BDF and Radau get the same system as the ODE of handcoded.py with `jac_sparsity`,
in the same run, at the same tolerances (0-10 s, rtol 1e-6, atol 1e-8) and output grid
(201 points). Errors: max |s - s_exact| over the grid and all masses relative to max |s_exact|,
against the exact solution of the linear ODE (simulate.py's reference). Seconds are the best
CPU time (`process_time`, BLAS single-threaded) of --repeat runs; "ratio" is ours / scipy's
same method. Goal: ratio <= 1.0 for N >= 100, <= 1.2 below, at comparable error.
"""

from __future__ import annotations

import os
import sys

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy loads: both sides timed single-threaded

import argparse  # noqa: E402
import cProfile  # noqa: E402
import pstats  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from handcoded import mass_chain  # noqa: E402
from simulate import reference_positions, relative_error  # noqa: E402
from solvers import constant_jacobian_system  # noqa: E402

from mphlang.runtime.simulate import simulate  # noqa: E402
from mphlang.runtime.system import DAESystem  # noqa: E402

STOP, RTOL, ATOL, POINTS = 10.0, 1e-6, 1e-8, 201
MASS, SPRING, DAMPER, FORCE = 0.5, 1000.0, 20.0, 10.0  # handcoded.mass_chain's defaults


def mass_chain_dae(n: int) -> DAESystem:
    """The 2N-unknown mass chain in implicit form (module docstring), y = (s, v)."""
    diff = sp.diags([np.ones(n), -np.ones(n - 1)], [0, -1], format="csr")  # s_i - s_{i-1}, s_0 = 0
    shift = sp.diags([np.ones(n - 1)], [1], shape=(n, n), format="csr")
    spread = shift - sp.identity(n)  # f -> f_{i+1} - f_i (without the end force)
    coupling = (spread @ diff).tocsr()
    dfdy = sp.bmat([[None, -sp.identity(n)], [-SPRING * coupling, -DAMPER * coupling]], format="coo")
    dfdyp = sp.diags(np.concatenate([np.ones(n), np.full(n, MASS)]), format="coo")

    def residual(t, y, yp, p, u):
        s, v = y[:n], y[n:]
        force = np.empty(n + 1)
        force[:n] = SPRING * np.diff(s, prepend=0.0) + DAMPER * np.diff(v, prepend=0.0)
        force[n] = FORCE
        return np.concatenate((yp[:n] - v, MASS * yp[n:] - (force[1:] - force[:-1])))

    names = [f"mass[{i + 1}].s" for i in range(n)] + [f"mass[{i + 1}].v" for i in range(n)]
    return constant_jacobian_system(names, residual, dfdy, dfdyp)


def best_cpu(fn, repeat: int):
    """(smallest CPU seconds of `repeat` calls, last result)."""
    best, out = np.inf, None
    for _ in range(repeat):
        start = time.process_time()
        out = fn()
        best = min(best, time.process_time() - start)
    return best, out


def run_ours(n: int, method: str, reference: np.ndarray, repeat: int) -> dict:
    system = mass_chain_dae(n)
    seconds, result = best_cpu(lambda: simulate(system, 0.0, STOP, solver=method, rtol=RTOL, atol=ATOL,
                                                points=POINTS), repeat)
    positions = result.trajectories[:n]
    stats = result.stats
    return {"seconds": seconds, "steps": stats["steps"], "rejected": stats["rejected"], "nfev": stats["nfev"],
            "njev": stats["njev"], "nlu": stats["nlu"], "status": result.status,
            "error": relative_error(positions, reference)}


def run_scipy(n: int, method: str, reference: np.ndarray, repeat: int) -> dict:
    ode = mass_chain(n)
    grid = np.linspace(0.0, STOP, POINTS)
    sparsity = ode.sparsity
    seconds, sol = best_cpu(lambda: solve_ivp(ode.f, (0.0, STOP), ode.y0, method=method, rtol=RTOL, atol=ATOL,
                                              jac_sparsity=sparsity, t_eval=grid), repeat)
    # scipy keeps no step counter; len(sol.t) is the output grid, so count the steps of a dense run
    steps = len(solve_ivp(ode.f, (0.0, STOP), ode.y0, method=method, rtol=RTOL, atol=ATOL,
                          jac_sparsity=sparsity).t) - 1
    return {"seconds": seconds, "steps": steps, "rejected": None, "nfev": int(sol.nfev), "njev": int(sol.njev),
            "nlu": int(sol.nlu), "status": "success" if sol.success else sol.message,
            "error": relative_error(sol.y[:n], reference)}


def compare(n: int, repeat: int) -> list[tuple[str, dict, float | None]]:
    """Rows (label, figures, ratio to scipy's same method) at size n."""
    reference = reference_positions(n, np.linspace(0.0, STOP, POINTS))
    rows = []
    for ours_name, scipy_name in (("bdf", "BDF"), ("radau", "Radau")):
        theirs = run_scipy(n, scipy_name, reference, repeat)
        mine = run_ours(n, ours_name, reference, repeat)
        rows.append((f"mphlang {ours_name}", mine, mine["seconds"] / theirs["seconds"]))
        rows.append((f"scipy {scipy_name}", theirs, None))
    return rows


def print_rows(n: int, rows) -> None:
    print(f"\nN = {n} masses ({2 * n} unknowns)")
    print(f"  {'solver':14s} {'seconds':>8s} {'ratio':>6s} {'steps':>6s} {'rej':>4s} {'nfev':>6s} {'njev':>5s} "
          f"{'nlu':>5s} {'ms/step':>8s} {'error':>9s}")
    for label, r, ratio in rows:
        ratio_text = f"{ratio:6.2f}" if ratio is not None else ""
        rejected = "" if r["rejected"] is None else str(r["rejected"])
        per_step = 1e3 * r["seconds"] / max(r["steps"], 1)
        print(f"  {label:14s} {r['seconds']:8.4f} {ratio_text:>6s} {r['steps']:6d} {rejected:>4s} {r['nfev']:6d} "
              f"{r['njev']:5d} {r['nlu']:5d} {per_step:8.3f} {r['error']:9.2e}"
              + ("" if r["status"] == "success" else f"  {r['status']}"))


def profile(method: str, n: int, lines: int = 30) -> None:
    """cProfile of one simulation of ours, sorted by internal time."""
    system = mass_chain_dae(n)
    profiler = cProfile.Profile()
    profiler.enable()
    simulate(system, 0.0, STOP, solver=method, rtol=RTOL, atol=ATOL, points=POINTS)
    profiler.disable()
    pstats.Stats(profiler).sort_stats("tottime").print_stats(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10,100,1000")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--profile", choices=("bdf", "radau"))
    parser.add_argument("--size", type=int, default=1000, help="N for --profile")
    args = parser.parse_args()
    if args.profile:
        profile(args.profile, args.size)
        return
    print(f"mass chain (hand-written 2N DAE), 0..{STOP} s, rtol {RTOL}, atol {ATOL}, {POINTS} output points; "
          f"best CPU seconds of {args.repeat}; error = max |s - s_exact| / max |s_exact|")
    for n in (int(s) for s in args.sizes.split(",")):
        print_rows(n, compare(n, args.repeat))


if __name__ == "__main__":
    main()
