"""Force-velocity curves of the semi-active damper, as a damper maker measures them.

Runs models/hydraulic/SemiActiveDamper.mph through the Python API for each valve current
(0.3 ... 1.6 A), with the rig stroking the rod sinusoidally at a peak rattle velocity of
1 m/s, and plots the damping force against the rod velocity over the last stroke cycle
(positive velocity: rebound, extension). A second panel shows the peak-force points of
several strokes (peak velocities 0.1 ... 1 m/s), the way test rigs report damper curves.

Usage: python models/hydraulic/damper_curves.py [-o FILE.png] [--currents 0.3 0.6 ...]
                                                 [--peak-velocities 0.1 0.5 1.0]
With a display and no -o it opens a window; without a display it writes damper_curves.png
in the current folder and prints the path. The 5 currents x 5 strokes take about a minute.
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

import numpy as np

import mphlang
from mphlang.cli import has_display  # the test `mph simulate --plot` makes: an X or Wayland display

MODEL = Path(__file__).resolve().with_name("SemiActiveDamper.mph")
CURRENTS = (0.3, 0.6, 0.9, 1.2, 1.6)
"""Valve currents in A, soft to hard."""
PEAK_VELOCITIES = (0.1, 0.25, 0.5, 0.75, 1.0)
"""Peak rod velocities of the strokes behind the peak-force points, in m/s."""
STROKE_FREQUENCY = 3.0
"""Rig stroke frequency in Hz (the model's default)."""
DEFAULT_OUTPUT = Path("damper_curves.png")
"""Where the figure goes when there is no display and no -o."""
FILE_BACKENDS = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}
"""matplotlib backends that cannot open a window."""


@functools.lru_cache(maxsize=None)
def stroke_cycle(model, current: float, v_peak: float, cycles: int = 2):
    """Velocity and damping force over the last of `cycles` stroke periods (each stroke simulated once)."""
    period = 1.0 / STROKE_FREQUENCY
    result = model.simulate(stop=cycles * period, params={"I": current, "v_peak": v_peak})
    t = np.asarray(result.t)
    last = t >= (cycles - 1) * period
    return np.asarray(result["v"])[last], np.asarray(result["f_damping"])[last]


def peak_forces(model, current: float, peak_velocities=PEAK_VELOCITIES):
    """(v_peak, rebound peak force, compression peak force) for each stroke."""
    rows = []
    for v_peak in peak_velocities:
        _, force = stroke_cycle(model, current, v_peak)
        rows.append((v_peak, force.max(), force.min()))
    return np.array(rows)


def plot_curves(model, currents, peak_velocities=PEAK_VELOCITIES):
    """Two panels: F-v loops at 1 m/s and peak-force curves, one colour per current; the Figure."""
    import matplotlib.pyplot as plt

    fig, (loops, peaks) = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    for current in currents:
        print(f"valve current {current:g} A: {len(set(peak_velocities) | {1.0})} strokes", flush=True)
        velocity, force = stroke_cycle(model, current, 1.0)
        line, = loops.plot(velocity, force / 1e3, label=f"{current:.1f} A")
        table = peak_forces(model, current, peak_velocities)
        v_both = np.concatenate([-table[::-1, 0], table[:, 0]])
        f_both = np.concatenate([table[::-1, 2], table[:, 1]])
        peaks.plot(v_both, f_both / 1e3, "o-", color=line.get_color(), label=f"{current:.1f} A")
    loops.set_title("Stroke at 1 m/s peak velocity")
    peaks.set_title("Peak force against peak velocity")
    for axis in (loops, peaks):
        axis.set_xlabel("rod velocity [m/s] (rebound > 0)")
        axis.axhline(0, color="grey", lw=0.5)
        axis.axvline(0, color="grey", lw=0.5)
        axis.grid(True, alpha=0.3)
        axis.legend(title="valve current")
    loops.set_ylabel("damping force [kN]")
    fig.tight_layout()
    return fig


def show_or_save(fig, output: Path | None) -> Path | None:
    """A window when there is no `output` and matplotlib can open one; else `output` (or
    DEFAULT_OUTPUT) written as a PNG. The path written, or None for a window."""
    import matplotlib.pyplot as plt

    if output is None and plt.get_backend().lower() not in FILE_BACKENDS:
        plt.show()
        return None
    path = (output or DEFAULT_OUTPUT).resolve()
    fig.savefig(path, dpi=120)
    return path


def main(argv=None) -> None:
    """Parse the command line, simulate the sweep, then show or write the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, default=None,
                        help=f"PNG to write (default: a window, or {DEFAULT_OUTPUT} here without a display)")
    parser.add_argument("--currents", type=float, nargs="+", default=list(CURRENTS), metavar="A")
    parser.add_argument("--peak-velocities", type=float, nargs="+", default=list(PEAK_VELOCITIES),
                        metavar="M_PER_S", help="peak rod velocities of the peak-force strokes")
    args = parser.parse_args(argv)
    import matplotlib

    if args.output is not None or not has_display():
        matplotlib.use("Agg")  # before pyplot: no window wanted, or none possible
    model = mphlang.load(str(MODEL))
    fig = plot_curves(model, args.currents, tuple(args.peak_velocities))
    written = show_or_save(fig, args.output)
    if written is not None:
        print(f"wrote {written}" + ("" if args.output else " (no window can be opened here)"))


if __name__ == "__main__":
    main()
