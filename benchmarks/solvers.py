"""Mass chain: our BDF and Radau on the DAE form against scipy's solve_ivp on the same ODE.

N masses m in a line, tied to a wall on the left by the first spring, joined by
springs k and dampers d, a constant force f on the last mass, all starting at
rest. As a DAE in y = [x, v]:

    x' - v = 0,     m v' - (k L x + d L v + f e_N) = 0,

with L the tridiagonal chain Laplacian (wall on the left, free on the right).
scipy gets the ODE y' = [v, (k L x + d L v + f e_N) / m] with `jac_sparsity`
(and, for a second baseline, the exact sparse Jacobian). The reference is
exact: y(t) = expm(A t)(y0 + A^{-1} b) - A^{-1} b, evaluated with
`scipy.sparse.linalg.expm_multiply`. Errors are the largest absolute error in x
on an 11-point grid, relative to max |x|.

Run: python benchmarks/solvers.py [N ...]   (default 10 100 1000). BLAS runs single-threaded
(set before numpy is imported) so that both sides are timed alike.
"""

from __future__ import annotations

import os
import sys
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    # before numpy loads: idle BLAS threads spinning on a shared machine made scipy's Radau 4x slower
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402
from scipy.sparse.linalg import expm_multiply, spsolve  # noqa: E402

from mphlang.runtime.simulate import simulate  # noqa: E402
from mphlang.runtime.system import DAESystem, SparsityPattern  # noqa: E402

MASS, SPRING, DAMPER, FORCE = 1.0, 100.0, 1.0, 1.0  # chain parameters
T_END, RTOL, ATOL = 10.0, 1e-6, 1e-8  # the benchmark's interval and tolerances
GRID = np.linspace(0.0, T_END, 11)  # where errors are measured
REPEAT = 5  # best of this many runs is reported


def laplacian(n: int) -> sp.csr_matrix:
    """Chain Laplacian: -2 on the diagonal (-1 on the free last mass), 1 off the diagonal."""
    main = -2.0 * np.ones(n)
    main[-1] = -1.0
    return sp.diags([np.ones(n - 1), main, np.ones(n - 1)], [-1, 0, 1], format="csr")


def chain_dae(n: int) -> DAESystem:
    """The chain as a DAESystem with a hand-vectorised residual and its exact Jacobian pattern."""
    lap = laplacian(n)
    force = np.zeros(n)
    force[-1] = FORCE
    eye = sp.identity(n, format="coo")
    dfdy = sp.bmat([[None, -eye], [-SPRING * lap, -DAMPER * lap]], format="coo")
    dfdyp = sp.diags(np.concatenate([np.ones(n), MASS * np.ones(n)]), format="coo")

    def residual(t, y, yp, p, u):
        x, v = y[:n], y[n:]
        acc = lap @ (SPRING * x + DAMPER * v) + force
        return np.concatenate([yp[:n] - v, MASS * yp[n:] - acc])

    return constant_jacobian_system([f"m{i}.x" for i in range(n)] + [f"m{i}.v" for i in range(n)],
                                    residual, dfdy, dfdyp)


def constant_jacobian_system(names: list[str], residual, dfdy: sp.coo_matrix, dfdyp: sp.coo_matrix) -> DAESystem:
    """A DAESystem of differential unknowns `names`, starting at 0, with the constant Jacobians
    dfdy, dfdyp (COO: their patterns are the system's)."""
    n = len(names)

    def jacobian(t, y, yp, p, u):
        return dfdy.data, dfdyp.data

    return DAESystem(
        names=names, differential=np.ones(n, bool), residual=residual, jacobian=jacobian,
        jac_y_pattern=SparsityPattern(dfdy.row, dfdy.col, (n, n)),
        jac_yp_pattern=SparsityPattern(dfdyp.row, dfdyp.col, (n, n)),
        y0=np.zeros(n), yp0=np.zeros(n), fixed=np.ones(n, bool), param_names=[], p=np.zeros(0))


def chain_ode(n: int):
    """(rhs, exact sparse Jacobian A, b) of y' = A y + b."""
    lap = laplacian(n)
    b = np.zeros(2 * n)
    b[-1] = FORCE / MASS
    a = sp.bmat([[None, sp.identity(n)], [SPRING / MASS * lap, DAMPER / MASS * lap]], format="csc")

    def rhs(t, y):
        x, v = y[:n], y[n:]
        return np.concatenate([v, (lap @ (SPRING * x + DAMPER * v)) / MASS + b[n:]])

    return rhs, a, b


def reference(n: int) -> np.ndarray:
    """Exact x on GRID, shape (n, len(GRID))."""
    _, a, b = chain_ode(n)
    shift = spsolve(a, b)
    y = expm_multiply(a, shift, start=0.0, stop=T_END, num=len(GRID), endpoint=True)
    return (y - shift)[:, :n].T


def best_time(fn) -> tuple[float, object]:
    """Smallest CPU time of REPEAT runs, and the last result.

    With BLAS single-threaded, CPU time is the work done, and unlike wall time it does not
    swing with the load of a shared machine.
    """
    best, out = np.inf, None
    for _ in range(REPEAT):
        start = time.process_time()
        out = fn()
        best = min(best, time.process_time() - start)
    return best, out


def relative_error(x: np.ndarray, x_ref: np.ndarray) -> float:
    return float(np.max(np.abs(x - x_ref)) / np.max(np.abs(x_ref)))


def run(n: int) -> list[tuple[str, float, float, int]]:
    """(label, seconds, error, steps) for each solver at chain size n."""
    x_ref = reference(n)
    system = chain_dae(n)
    rhs, a, _ = chain_ode(n)
    sparsity = (a != 0).astype(int)
    rows = []
    for method in ("bdf", "radau"):
        seconds, r = best_time(lambda m=method: simulate(system, 0, T_END, solver=m, rtol=RTOL, atol=ATOL,
                                                        points=len(GRID)))
        x = np.vstack([r[f"m{i}.x"] for i in range(n)])
        rows.append((f"mphlang {method}", seconds, relative_error(x, x_ref), r.stats["steps"]))
    for method in ("BDF", "Radau"):
        for label, kwargs in (("jac_sparsity", {"jac_sparsity": sparsity}), ("exact jac", {"jac": a})):
            seconds, s = best_time(lambda m=method, kw=kwargs: solve_ivp(
                rhs, (0, T_END), np.zeros(2 * n), method=m, rtol=RTOL, atol=ATOL, t_eval=GRID, **kw))
            rows.append((f"scipy {method} ({label})", seconds, relative_error(s.y[:n], x_ref), len(s.t)))
    return rows


def main(sizes: list[int]) -> None:
    print(f"mass chain, 0..{T_END} s, rtol {RTOL}, atol {ATOL}; best CPU seconds of {REPEAT}; error = max |x - x_exact| / max |x|")
    for n in sizes:
        rows = run(n)
        print(f"\nN = {n} masses ({2 * n} unknowns)")
        print(f"  {'solver':34s} {'seconds':>9s} {'error':>10s} {'ratio':>7s}")
        scipy_same = {"bdf": rows[2][1], "radau": rows[4][1]}
        for label, seconds, error, _ in rows:
            key = label.split()[1].lower()
            ratio = f"{seconds / scipy_same[key]:7.2f}" if label.startswith("mphlang") else ""
            print(f"  {label:34s} {seconds:9.4f} {error:10.2e} {ratio}")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [10, 100, 1000])
