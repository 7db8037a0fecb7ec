"""The robustness matrix of constrained mechanics (issue 14): every case, tolerance and solver.

Cases: the IVP Test Set car axis (index 3) and Andrews' squeezer (index 3, seven bodies),
the Cartesian pendulum released at 30 and 90 degrees and started fast enough to loop over
the top, the slider-crank, the four-bar and the double four-bar of models/mechanical/, and
the transistor amplifier (index 1, stiff). Each runs at rtol = atol = 1e-6, 1e-8, 1e-10
with BDF and Radau, through the whole pipeline (`mphlang.load(...).simulate`).

Accuracy: significant correct digits at the end time, the IVP Test Set's mixed measure
-log10(max_i |y_i - ref_i| / (1 + |ref_i|)) (its `mescd` with atol = rtol), over the
positions and velocities of each case (Andrews: the seven angles; the test set's
velocities of the dependent angles are themselves good to 7.6 digits only, since their
reference angles' 1e-9 error is multiplied by the crank speed of 1,140 rad/s). The
reference is the test set's published solution for the car axis, Andrews and the
transistor, and otherwise the hand-written minimal-coordinate model of
`minimal_coordinates.py` solved by `solve_ivp` at rtol = atol = 1e-13 (DOP853; Radau for
the stiff transistor).

Speed: the same mechanism hand-written in one minimal coordinate, solved by scipy with
each candidate method over a ladder of tolerances in the same run; our CPU seconds are
divided by those of the fastest hand-written run that reaches at least our digits (or the
most accurate one, marked `>`, when none does). CPU seconds (`process_time`) because the
machine is shared; wall seconds are reported too. Compilation is excluded (done once per
case before the runs); our time includes initialization and 11 consistent output points.

Goals (issue 14): no failure; digits >= 4 / 6 / 8 at 1e-6 / 1e-8 / 1e-10; at most 2x the
hand-written model.

Run: python benchmarks/mechanisms.py [--only NAME,...] [--solvers bdf,radau]
     [--tols 1e-6,1e-8,1e-10] [--json OUT] [--markdown OUT] [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy loads: see benchmarks/common.py SINGLE_THREAD_ENV

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import minimal_coordinates as mc  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent / "mechanisms"
TOLERANCES = (1e-6, 1e-8, 1e-10)  # rtol = atol of the matrix
GOAL_DIGITS = {1e-6: 4.0, 1e-8: 6.0, 1e-10: 8.0}  # issue 14
REFERENCE_TOL = 1e-13  # rtol = atol of the hand-written reference solutions
HAND_TOLERANCES = tuple(10.0 ** -k for k in range(3, 13))  # the hand-written runs' ladder
NONSTIFF_METHODS = ("DOP853", "RK45", "LSODA")  # scipy's candidates for a non-stiff hand-written model
STIFF_METHODS = ("LSODA", "BDF", "Radau")  # ... and for a stiff one
HAND_BUDGET = 5.0  # CPU seconds of one hand-written run after which its method's ladder stops
OUTPUT_POINTS = 11  # output points of our runs
MAX_DIGITS = 16.0  # digits of an exact match

CAR_AXIS_T3 = [0.4934557842755629e-001, 0.4969894602303324e+000, 0.1041742524885400e+001,
               0.3739110272652214e+000, -0.7705836840321485e-001, 0.7446866596327776e-002,
               0.1755681574942899e-001, 0.7703410437794031e+000]
"""IVP Test Set, caraxis.f `solut`: xl, yl, xr, yr, ul, vl, ur, vr at t = 3."""
ANDREWS_T003 = [0.1581077119629904e+2, -0.1575637105984298e+2, 0.4082224013073101e-1,
                -0.5347301163226948e+0, 0.5244099658805304e+0, 0.5347301163226948e+0,
                0.1048080741042263e+1]
"""IVP Test Set, andrews.f `solut`: the seven angles at t = 0.03."""
TRANSISTOR_T02 = [-0.5562145012262709e-002, 0.3006522471903042e+001, 0.2849958788608128e+001,
                  0.2926422536206241e+001, 0.2704617865010554e+001, 0.2761837778393145e+001,
                  0.4770927631616772e+001, 0.1236995868091548e+001]
"""IVP Test Set, transamp.f `solut`: U1 ... U8 at t = 0.2."""


@dataclass(frozen=True)
class Case:
    """One mechanism of the matrix."""

    name: str
    path: Path
    model: str | None
    """The class in the file (None: the only model)."""
    stop: float
    names: tuple[str, ...]
    """Our variables compared, in the order of `published` and of the hand model's `observe`."""
    hand: Callable[[], mc.HandModel]
    published: tuple[float, ...] | None = None
    """The IVP Test Set's reference values at `stop`, or None (then the hand model at 1e-13 is it)."""


MECHANICAL = ROOT / "models" / "mechanical"
PENDULUM_NAMES = ("x", "y", "vx", "vy")
CASES = [
    Case("CarAxis", HERE / "CarAxis.mph", None, 3.0, ("xl", "yl", "xr", "yr", "ul", "vl", "ur", "vr"),
         mc.car_axis, tuple(CAR_AXIS_T3)),
    Case("Andrews", HERE / "AndrewsSqueezer.mph", None, 0.03,
         ("beta", "theta", "gamma", "phi", "delta", "omega", "epsilon"),
         lambda: _positions_only(mc.andrews(), 7), tuple(ANDREWS_T003)),
    Case("Pendulum30", HERE / "CartesianPendulum.mph", "Pendulum30", 10.0, PENDULUM_NAMES,
         lambda: mc.pendulum(np.pi / 6, 0.0)),
    Case("Pendulum90", HERE / "CartesianPendulum.mph", "Pendulum90", 10.0, PENDULUM_NAMES,
         lambda: mc.pendulum(np.pi / 2, 0.0)),
    Case("PendulumLoop", HERE / "CartesianPendulum.mph", "PendulumLoop", 10.0, PENDULUM_NAMES,
         lambda: mc.pendulum(0.0, 7.0)),
    Case("SliderCrank", MECHANICAL / "SliderCrank.mph", None, 2.0, ("crankJoint.phi", "crankJoint.w", "guide.s"),
         mc.slider_crank),
    Case("FourBar", MECHANICAL / "FourBar.mph", None, 3.0,
         ("jointA.phi", "jointA.w", "rocker.frame_a.x", "rocker.frame_a.y"), mc.four_bar),
    Case("DoubleFourBar", MECHANICAL / "DoubleFourBar.mph", None, 3.0,
         ("jointA.phi", "jointA.w", "rocker.frame_a.x", "rocker.frame_a.y", "rocker2.frame_a.x",
          "rocker2.frame_a.y"), mc.double_four_bar),
    Case("Transistor", HERE / "TransistorAmplifier.mph", None, 0.2, tuple(f"U[{i}]" for i in range(1, 9)),
         mc.transistor, tuple(TRANSISTOR_T02)),
]


def _positions_only(model: mc.HandModel, count: int) -> mc.HandModel:
    """The hand model observing only its first `count` values."""
    return mc.HandModel(model.rhs, model.z0, lambda t, z: model.observe(t, z)[:count], model.stiff)


def mixed_digits(values, reference) -> float:
    """The IVP Test Set's mixed significant correct digits -log10(max |v - ref| / (1 + |ref|))."""
    values, reference = np.asarray(values, float), np.asarray(reference, float)
    if not np.all(np.isfinite(values)):
        return 0.0
    error = float(np.max(np.abs(values - reference) / (1.0 + np.abs(reference))))
    return MAX_DIGITS if error == 0 else min(MAX_DIGITS, -math.log10(error))


# ---- the hand-written minimal-coordinate models ----------------------------------------------------
def solve_hand(model: mc.HandModel, stop: float, method: str, rtol: float) -> tuple[np.ndarray | None, dict]:
    """The observed values at `stop` (None on failure) and the run's cost."""
    start, start_cpu = time.perf_counter(), time.process_time()
    with np.errstate(all="ignore"):
        sol = solve_ivp(model.rhs, (0.0, stop), model.z0, method=method, rtol=rtol, atol=rtol)
    cost = {"cpu": time.process_time() - start_cpu, "wall": time.perf_counter() - start, "nfev": int(sol.nfev)}
    if sol.status != 0:
        return None, cost
    return np.asarray(model.observe(stop, sol.y[:, -1]), float), cost


def reference_values(case: Case) -> tuple[np.ndarray, str]:
    """The case's reference at its end time and where it comes from."""
    if case.published is not None:
        return np.array(case.published), "IVP Test Set"
    model = case.hand()
    method = "Radau" if model.stiff else "DOP853"
    values, _ = solve_hand(model, case.stop, method, REFERENCE_TOL)
    return values, f"minimal coordinates, {method} at {REFERENCE_TOL:g}"


def hand_ladder(case: Case, reference: np.ndarray, target: float, repeat: int) -> list[dict]:
    """Each candidate method down the tolerance ladder until it reaches `target` digits (or spends
    HAND_BUDGET CPU seconds on one run): digits and the best of `repeat` CPU times per run."""
    records = []
    for method in STIFF_METHODS if case.hand().stiff else NONSTIFF_METHODS:
        for rtol in HAND_TOLERANCES:
            runs = [solve_hand(case.hand(), case.stop, method, rtol) for _ in range(repeat)]
            values, _ = runs[0]
            best = min(runs, key=lambda run: run[1]["cpu"])[1]
            digits = mixed_digits(values, reference) if values is not None else 0.0
            records.append({"method": method, "rtol": rtol, "digits": digits, **best})
            if digits >= target or best["cpu"] > HAND_BUDGET:
                break
    return records


def fastest_at(hand: list[dict], digits: float) -> tuple[dict, bool]:
    """The cheapest hand-written run with at least `digits` (True), else the most accurate (False)."""
    enough = [r for r in hand if r["digits"] >= digits]
    if enough:
        return min(enough, key=lambda r: r["cpu"]), True
    return max(hand, key=lambda r: (r["digits"], -r["cpu"])), False


# ---- our runs ----------------------------------------------------------------------------------------
def run_ours(model, case: Case, solver: str, tol: float, reference: np.ndarray) -> dict:
    """One simulation of the compiled model: status, counters, seconds, digits."""
    start, start_cpu = time.perf_counter(), time.process_time()
    result = model.simulate(stop=case.stop, solver=solver, rtol=tol, atol=tol, points=OUTPUT_POINTS)
    cpu, wall = time.process_time() - start_cpu, time.perf_counter() - start
    stats = result.stats or {}
    record = {"case": case.name, "solver": solver, "tol": tol, "status": result.status,
              "message": result.message, "t_reached": result.t_reached, "cpu": cpu, "wall": wall,
              **{key: int(stats.get(key, 0)) for key in ("steps", "rejected", "nfev", "njev", "nlu",
                                                         "state_switches")}}
    done = result.status == "success"
    record["digits"] = mixed_digits([result[name][-1] for name in case.names], reference) if done else 0.0
    return record


def run_case(case: Case, solvers, tolerances, repeat: int) -> dict:
    """Compile once, then every (solver, tolerance), and the hand-written ladder."""
    import mphlang

    reference, source = reference_values(case)
    model = mphlang.load(case.path, case.model)
    start_cpu = time.process_time()
    model.compiled  # noqa: B018 - compile (or load from the cache) outside the timed runs
    compile_cpu = time.process_time() - start_cpu
    runs = [run_ours(model, case, solver, tol, reference) for solver in solvers for tol in tolerances]
    hand = hand_ladder(case, reference, max(r["digits"] for r in runs), repeat)
    for record in runs:
        best, reached = fastest_at(hand, record["digits"])
        record.update({"hand_method": best["method"], "hand_rtol": best["rtol"], "hand_cpu": best["cpu"],
                       "hand_digits": best["digits"], "hand_reached": reached,
                       "ratio": record["cpu"] / best["cpu"] if best["cpu"] > 0 else math.inf})
        print(_line(record), flush=True)
    return {"case": case.name, "reference": source, "compile_cpu": compile_cpu, "runs": runs, "hand": hand}


# ---- report ------------------------------------------------------------------------------------------
HEADER = ("| case | solver | tol | status | steps | rejected | nfev | njev | switches | CPU s | wall s "
          "| digits (goal) | hand-written: method @ rtol, CPU s, digits | ratio |")


def _line(r: dict) -> str:
    goal = GOAL_DIGITS.get(r["tol"], 0.0)
    mark = "" if r["digits"] >= goal else " **below**"
    status = r["status"] if r["status"] == "success" else f"{r['status']} at t={r['t_reached']:.4g}"
    hand = f"{r['hand_method']} @ {r['hand_rtol']:.0e}, {r['hand_cpu']:.3g}, {r['hand_digits']:.1f}"
    ratio = f"{'' if r['hand_reached'] else '>'}{r['ratio']:.2g}"
    return (f"| {r['case']} | {r['solver']} | {r['tol']:.0e} | {status} | {r['steps']} | {r['rejected']} "
            f"| {r['nfev']} | {r['njev']} | {r['state_switches']} | {r['cpu']:.3g} | {r['wall']:.3g} "
            f"| {r['digits']:.1f} ({goal:.0f}){mark} | {hand} | {ratio} |")


def markdown(results: list[dict]) -> str:
    """The matrix as a markdown table, then the failures with their messages and a summary."""
    lines = [HEADER, "|" + "---|" * (HEADER.count("|") - 1)]
    runs = [r for case in results for r in case["runs"]]
    lines += [_line(r) for r in runs]
    failed = [r for r in runs if r["status"] != "success"]
    below = [r for r in runs if r["status"] == "success" and r["digits"] < GOAL_DIGITS.get(r["tol"], 0.0)]
    slow = [r for r in runs if r["status"] == "success" and r["ratio"] > 2.0]
    lines += ["", "References: " + "; ".join(f"{c['case']}: {c['reference']}" for c in results), "",
              f"Failures: {len(failed)} of {len(runs)}; below the digit goal: {len(below)}; "
              f"over 2x the hand-written model: {len(slow)}."]
    lines += [f"- {r['case']} {r['solver']} {r['tol']:.0e}: {r['message']}" for r in failed]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", help="comma-separated case names")
    parser.add_argument("--solvers", default="bdf,radau")
    parser.add_argument("--tols", default=",".join(f"{t:g}" for t in TOLERANCES))
    parser.add_argument("--repeat", type=int, default=1, help="hand-written runs per (method, rtol), best kept")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--markdown", type=Path)
    args = parser.parse_args(argv)
    wanted = set(args.only.split(",")) if args.only else None
    cases = [c for c in CASES if wanted is None or c.name in wanted]
    solvers = args.solvers.split(",")
    tolerances = [float(t) for t in args.tols.split(",")]
    print(HEADER, flush=True)
    results = [run_case(case, solvers, tolerances, args.repeat) for case in cases]
    text = markdown(results)
    print(text)
    if args.markdown:
        args.markdown.write_text(text)
    if args.json:
        args.json.write_text(json.dumps({"load": os.getloadavg(), "results": results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
