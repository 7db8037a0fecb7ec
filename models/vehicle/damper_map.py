"""The quasi-static damper map of the car, fitted from rig sweeps of the hydraulic damper.

The rig (models/vehicle/DamperRig.mph) strokes Car.HydraulicDamper sinusoidally at 3 Hz; a
stroke of peak velocity v_peak gives the rebound force at +v_peak and the compression force at
-v_peak, read at the instants of peak velocity (where the rod does not accelerate), as damper
makers measure peak-force-velocity curves. Sweeping the valve current over CURRENTS and the
peak velocity over SPEEDS gives the points of

    Car.DamperMap.force    force(current, rattle velocity), [N]; 0 at v = 0

and, by inverting it current-wise (the force grows with the current at every velocity),

    Car.DamperMap.current  current(rattle velocity, wanted force), [A], saturated to 0.3 ... 1.6 A,

the inverse actuator of the controller. A force the damper cannot give (against the velocity,
or below the 0.3 A curve) gets 0.3 A, one above the 1.6 A curve gets 1.6 A. Near v = 0 every
current gives almost no force, so the inverse is regularised: its v = 0 column is 0.3 A and the
table blends linearly to the true inverse at |v| = V_REG.

    python models/vehicle/damper_map.py                  # sweep (parallel), rewrite Car.DamperMap
    python models/vehicle/damper_map.py --plot map.png   # also plot the family of curves
    python models/vehicle/damper_map.py --sweep models/vehicle/damper_sweep.csv  # refit, run only new points
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import sys
from pathlib import Path

import numpy as np

import generated

HERE = Path(__file__).resolve().parent
RIG = HERE / "DamperRig.mph"
CAR = HERE / "Car.mph"
CURRENTS = (0.1, 0.3, 0.6, 0.9, 1.2, 1.5, 1.6, 1.8)
"""Valve currents of the map rows, A: the driver's range 0.3 ... 1.6 A and a row beyond each end, so
that the smooth map has no kink where the controller saturates the current."""
SPEEDS = (0.025, 0.05, 0.1, 0.2, 0.35, 0.6, 1.0, 1.6)
"""Peak rattle velocities of the rig strokes, m/s (the map columns are -SPEEDS, 0, SPEEDS)."""
STROKE_FREQUENCY = 3.0
"""Rig stroke frequency, Hz (the rig's default)."""
I_MIN, I_MAX = 0.3, 1.6
"""Current range of the valve driver, A."""
V_REG = 0.05
"""Half width of the regularisation of the inverse around v = 0, m/s."""
INVERSE_SPEEDS = (V_REG, 0.1, 0.2, 0.4, 0.7, 1.0, 1.6)
"""Rattle velocities of the inverse table (its rows are -SPEEDS, 0, SPEEDS), m/s."""
INVERSE_FORCES = (100, 300, 600, 1000, 1500, 2200, 3200, 4500, 7000, 20000)
"""Wanted force magnitudes of the inverse table, N (its columns are -FORCES, 0, FORCES)."""

BEGIN, END = "  // BEGIN generated:damper-map (models/vehicle/damper_map.py)\n", "  // END generated:damper-map\n"

_MODEL = None


def _rig():
    """The rig model of this process, compiled once (workers each load it from the cache)."""
    global _MODEL
    if _MODEL is None:
        import mphlang

        _MODEL = mphlang.load(str(RIG))
    return _MODEL


def stroke_peaks(current: float, v_peak: float) -> tuple[float, float]:
    """(rebound force at +v_peak, compression force at -v_peak) of the second stroke period.

    v = v_peak*cos(2*pi*f*t): -v_peak at t = 1.5/f and +v_peak at t = 2/f, both on the output grid.
    """
    f = STROKE_FREQUENCY
    result = _rig().simulate(stop=2 / f, interval=1 / (300 * f), rtol=1e-6,
                             params={"I": current, "v_peak": v_peak, "f": f})
    if not result.success:
        raise RuntimeError(f"rig run at {current} A, {v_peak} m/s failed: {result.message}")
    t, force = np.asarray(result.t), np.asarray(result["f_damping"])
    return float(np.interp(2 / f, t, force)), float(np.interp(1.5 / f, t, force))


def sweep(workers: int | None = None, known: dict | None = None) -> np.ndarray:
    """Peak forces, shape (len(CURRENTS), len(SPEEDS), 2): [..., 0] rebound, [..., 1] compression.

    Runs in a process pool; the (current, v_peak) pairs in `known` are not run again.
    """
    known = dict(known or {})
    jobs = [(i, v) for i in CURRENTS for v in SPEEDS if (i, v) not in known]
    if jobs:
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
            known.update(zip(jobs, pool.map(stroke_peaks, *zip(*jobs))))
    return np.array([known[i, v] for i in CURRENTS for v in SPEEDS]).reshape(len(CURRENTS), len(SPEEDS), 2)


def force_table(peaks: np.ndarray) -> np.ndarray:
    """The map in Table2D layout: [0, velocities; currents, forces]."""
    velocities = np.concatenate([-np.array(SPEEDS[::-1]), [0.0], SPEEDS])
    forces = np.concatenate([peaks[:, ::-1, 1], np.zeros((len(CURRENTS), 1)), peaks[:, :, 0]], axis=1)
    table = np.zeros((len(CURRENTS) + 1, len(velocities) + 1))
    table[0, 1:], table[1:, 0], table[1:, 1:] = velocities, CURRENTS, forces
    return table


def _slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Node slopes of Table2D's smooth option (along axis 0 of y): central differences inside,
    one-sided at the ends."""
    x = x.reshape((-1,) + (1,) * (y.ndim - 1))
    m = np.empty_like(y)
    m[1:-1] = (y[2:] - y[:-2]) / (x[2:] - x[:-2])
    m[0], m[-1] = (y[1] - y[0]) / (x[1] - x[0]), (y[-1] - y[-2]) / (x[-1] - x[-2])
    return m


def interpolate(table: np.ndarray, u1: float, u2: np.ndarray) -> np.ndarray:
    """Blocks.Table2D with smoothness ContinuousDerivative at (u1, u2[k]), inputs clamped."""
    from scipy.interpolate import CubicHermiteSpline

    x1, x2, values = table[1:, 0], table[0, 1:], table[1:, 1:]
    u2 = np.clip(np.asarray(u2, dtype=float), x2[0], x2[-1])
    rows = np.array([CubicHermiteSpline(x2, v, _slopes(x2, v))(u2) for v in values])
    column = CubicHermiteSpline(x1, rows, _slopes(x1, rows), axis=0)
    return column(np.clip(u1, x1[0], x1[-1]))


def _current_for(table: np.ndarray, v: float, force: float) -> float:
    """The current whose map force at velocity v is `force` (bisection; saturated)."""
    if v == 0 or force * v <= 0:
        return I_MIN
    lo, hi = I_MIN, I_MAX
    if abs(force) <= abs(interpolate(table, lo, [v])[0]):
        return I_MIN
    if abs(force) >= abs(interpolate(table, hi, [v])[0]):
        return I_MAX
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if abs(interpolate(table, mid, [v])[0]) < abs(force) else (lo, mid)
    return 0.5 * (lo + hi)


def current_table(table: np.ndarray) -> np.ndarray:
    """The inverse actuator in Table2D layout: [0, wanted forces; rattle velocities, currents]."""
    velocities = np.concatenate([-np.array(INVERSE_SPEEDS[::-1]), [0.0], INVERSE_SPEEDS])
    forces = np.concatenate([-np.array(INVERSE_FORCES[::-1], float), [0.0], INVERSE_FORCES])
    inverse = np.zeros((len(velocities) + 1, len(forces) + 1))
    inverse[0, 1:], inverse[1:, 0] = forces, velocities
    for i, v in enumerate(velocities):
        inverse[i + 1, 1:] = [_current_for(table, v, f) for f in forces]
    return inverse


def monotonicity_problems(table: np.ndarray, tolerance: float = 1.0) -> list[str]:
    """Where the smooth map is not increasing in velocity or in current by more than `tolerance` N
    (the cubic between data points may wiggle by a fraction of a newton near v = 0)."""
    v = np.linspace(table[0, 1], table[0, -1], 801)
    currents = np.linspace(I_MIN, I_MAX, 27)
    curves = np.array([interpolate(table, i, v) for i in currents])
    problems = []
    if np.any(np.diff(curves, axis=1) < -tolerance):
        problems.append("force decreases with velocity somewhere")
    if np.any(np.diff(curves[:, v > 0], axis=0) < -tolerance) or \
            np.any(np.diff(curves[:, v < 0], axis=0) > tolerance):
        problems.append("force magnitude decreases with current somewhere")
    return problems


def _matrix(name: str, table: np.ndarray, description: str) -> str:
    rows = [", ".join(f"{x:.6g}" for x in row) for row in table]
    body = ";\n      ".join(rows)
    return f"    constant Real {name}[{table.shape[0]}, {table.shape[1]}] = [\n      {body}]\n      \"{description}\";\n"


def section(forces: np.ndarray, currents: np.ndarray) -> str:
    """The generated DamperMap package, as it stands in Car.mph."""
    return "".join([
        BEGIN,
        f'  package DamperMap "Quasi-static map of Car.HydraulicDamper: peak forces of 3 Hz rig strokes, '
        f'{len(CURRENTS)} currents x {len(SPEEDS)} speeds each way"\n',
        _matrix("force", forces, "Force [N] (tension positive): currents (first column, A), rattle velocities "
                                 "(first row, m/s)"),
        _matrix("current", currents, "Inverse: current [A] for rattle velocities (first column, m/s) and wanted "
                                     "forces (first row, N); 0.3 A at v = 0"),
        "  end DamperMap;\n",
        END,
    ])


def replace_section(text: str, new: str) -> str:
    """`text` with its generated damper-map section replaced by `new`."""
    return generated.replace_section(text, new, BEGIN, END)


def plot(table: np.ndarray, output: Path) -> None:
    """The fitted family: force against rattle velocity, one curve per current, with the rig points."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    v = np.linspace(-1.0, 1.0, 401)
    fig, axis = plt.subplots(figsize=(7.5, 5))
    for i, current in enumerate(CURRENTS):
        if not I_MIN <= current <= 1.5:  # the study's figure: 0.3 ... 1.5 A
            continue
        line, = axis.plot(v, interpolate(table, current, v) / 1e3, label=f"{current:.1f} A")
        inside = np.abs(table[0, 1:]) <= 1.0
        axis.plot(table[0, 1:][inside], table[i + 1, 1:][inside] / 1e3, "o", ms=3, color=line.get_color())
    axis.set_xlabel("rattle velocity [m/s] (rebound > 0)")
    axis.set_ylabel("damper force [kN] (tension > 0)")
    axis.set_title("Quasi-static map of the semi-active damper (points: rig sweep)")
    axis.axhline(0, color="grey", lw=0.5)
    axis.axvline(0, color="grey", lw=0.5)
    axis.grid(True, alpha=0.3)
    axis.legend(title="valve current", ncol=2)
    fig.tight_layout()
    fig.savefig(output, dpi=120)


def _save(peaks: np.ndarray, path: Path) -> None:
    rows = [f"{i},{v},{float(peaks[a, b, 0])!r},{float(peaks[a, b, 1])!r}"
            for a, i in enumerate(CURRENTS) for b, v in enumerate(SPEEDS)]
    path.write_text("current,v_peak,rebound,compression\n" + "\n".join(rows) + "\n")


def _load(path: Path) -> dict:
    """The rig runs of a saved sweep: (current, v_peak) -> (rebound, compression)."""
    data = np.atleast_2d(np.loadtxt(path, delimiter=",", skiprows=1))
    return {(float(i), float(v)): (float(r), float(c)) for i, v, r, c in data}


def main(argv=None) -> int:
    """Sweep the rig (or read a saved sweep), fit the map and its inverse, rewrite Car.DamperMap."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=Path, help="reuse the rig runs saved in this CSV (only missing ones run)")
    parser.add_argument("--save", type=Path, default=HERE / "damper_sweep.csv", help="where a new sweep is saved")
    parser.add_argument("--workers", type=int, default=None, help="parallel rig runs (default: every core)")
    parser.add_argument("--plot", type=Path, help="write the family of force-velocity curves")
    args = parser.parse_args(argv)
    known = _load(args.sweep) if args.sweep else {}
    peaks = sweep(args.workers, known)
    if len(known) < peaks.shape[0] * peaks.shape[1]:
        _save(peaks, args.save)
        print(f"ran {peaks.shape[0] * peaks.shape[1] - len(known)} rig strokes -> {args.save}")
    forces = force_table(peaks)
    for problem in monotonicity_problems(forces):
        print(f"warning: the fitted map is not monotone: {problem}", file=sys.stderr)
    CAR.write_text(replace_section(CAR.read_text(), section(forces, current_table(forces))))
    print(f"wrote Car.DamperMap into {CAR}")
    if args.plot:
        plot(forces, args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
