"""The random road of the car models: draws the harmonics of Car.RoadSample and evaluates the road.

Each wheel track is white noise filtered by H(s) = 1/(s + 2*pi*n0) along the road (s per metre,
n0 the corner spatial frequency), so its one-sided power spectral density is

    G(n) = G0 * n0^2 / (n^2 + n0^2)        (n in cycles per metre),

flat below n0 and falling as n^-2 above it, the slope of the ISO 8608 road classes. A sample
path is realised by the spectral representation (M. Shinozuka, G. Deodatis, "Simulation of
stochastic processes by spectral representation", Appl. Mech. Rev. 44(4), 1991):

    z(x) = sum_k a_k cos(2*pi*n_k*x + phi_k),   a_k = sqrt(2*G(n_k)*dn_k),

with N log-spaced frequency bins of width dn_k between N_MIN and N_MAX, n_k drawn inside its
bin (so the sum never repeats), and phases phi_k uniform on [0, 2*pi), independently for the
left and the right track, from numpy's PCG64 generator seeded with `seed`. G0 is then set so
that the highest |z| under any wheel over the first 12 s at the design speed is PEAK = 4.2 cm,
the peak amplitude of the study's rig signal. The rear wheels run on the same tracks
wheelbase/speed later; the model fades each track in over its first FADE_LENGTH metres.

    python models/vehicle/road.py                 # rewrite Car.RoadSample in Car.mph (seed 1)
    python models/vehicle/road.py --check         # exit 1 if Car.mph is not what the seed gives
    python models/vehicle/road.py --plot road.png # the four wheel inputs over 12 s
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import generated

CAR = Path(__file__).resolve().with_name("Car.mph")
SEED = 1
HARMONICS = 80
"""Number of harmonics per track."""
N_MIN, N_MAX = 0.01, 1.25
"""Spatial frequency band in cycles/m: wavelengths 100 m ... 0.8 m, 0.2 ... 25 Hz at 20 m/s (a rig's
band; shorter waves are filtered out by the tyre's contact patch anyway)."""
N0 = 0.05
"""Corner of the filter in cycles/m (1 Hz at 20 m/s): below it the PSD is flat."""
PEAK = 0.042
"""Peak road height under any wheel over DURATION seconds, m."""
SPEED = 20.0
"""Design speed, m/s (the Chassis default)."""
WHEELBASE = 2.843
"""m (the Chassis default)."""
FADE_LENGTH = 20.0
"""m (the Road default): the road fades in over its first metres."""
DURATION = 12.0
"""s, the length of a rig run."""

BEGIN, END = "  // BEGIN generated:road (models/vehicle/road.py)\n", "  // END generated:road\n"


def psd_shape(n: np.ndarray) -> np.ndarray:
    """G(n)/G0 of white noise through 1/(s + 2*pi*N0)."""
    return N0**2 / (n**2 + N0**2)


def draw(seed: int = SEED) -> dict[str, np.ndarray]:
    """Frequencies, unscaled amplitudes and left/right phases of one road."""
    rng = np.random.Generator(np.random.PCG64(seed))
    edges = np.geomspace(N_MIN, N_MAX, HARMONICS + 1)
    n = np.exp(rng.uniform(np.log(edges[:-1]), np.log(edges[1:])))
    amplitude = np.sqrt(2 * psd_shape(n) * np.diff(edges))
    phases = rng.uniform(0, 2 * np.pi, size=(2, HARMONICS))
    return {"n": n, "amplitude": amplitude, "phaseLeft": phases[0], "phaseRight": phases[1]}


def fade(x: np.ndarray, length: float = FADE_LENGTH) -> np.ndarray:
    """0 before the profile, 3q^2 - 2q^3 with q = x/length, 1 after `length` (the model's Track)."""
    q = np.clip(x / length, 0.0, 1.0)
    return q**2 * (3 - 2 * q)


def track(road: dict, phase: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Height of one track at road positions x, faded in."""
    harmonics = road["amplitude"][:, None] * np.cos(2 * np.pi * road["n"][:, None] * x[None, :] + phase[:, None])
    return fade(x) * harmonics.sum(axis=0)


def wheel_heights(road: dict, t: np.ndarray, speed: float = SPEED, wheelbase: float = WHEELBASE) -> np.ndarray:
    """Road height under wheels 1 (front left) ... 4 (rear right) at times t, shape (4, len(t))."""
    front, rear = speed * t, speed * t - wheelbase
    return np.array([track(road, road["phaseLeft"], front), track(road, road["phaseRight"], front),
                     track(road, road["phaseLeft"], rear), track(road, road["phaseRight"], rear)])


def scaled(road: dict) -> dict:
    """The road with its amplitudes scaled to the peak PEAK over DURATION."""
    peak = np.abs(wheel_heights(road, np.linspace(0, DURATION, 24001))).max()
    return dict(road, amplitude=road["amplitude"] * PEAK / peak)


def _array(name: str, values: np.ndarray, unit: str, description: str) -> str:
    numbers = [f"{v:.10g}" for v in values]
    lines, line = [], []
    for number in numbers:
        if sum(len(s) + 2 for s in line) + len(number) > 96:
            lines.append(", ".join(line))
            line = []
        line.append(number)
    lines.append(", ".join(line))
    body = ",\n      ".join(lines)
    return (f'    constant Real {name}[{len(values)}](each unit = "{unit}") = {{\n      {body}}}\n'
            f'      "{description}";\n')


def section(seed: int = SEED) -> str:
    """The generated RoadSample package, as it stands in Car.mph."""
    road = scaled(draw(seed))
    return "".join([
        BEGIN,
        f'  package RoadSample "Road of seed {seed}: {HARMONICS} harmonics per track, PSD ~ 1/(n^2 + {N0}^2) '
        f'on {N_MIN} ... {N_MAX} cycles/m, peak {PEAK} m over {DURATION:g} s at {SPEED:g} m/s"\n',
        _array("n", road["n"], "1/m", "Spatial frequencies (cycles per metre)"),
        _array("amplitude", road["amplitude"], "m", "Amplitudes"),
        _array("phaseLeft", road["phaseLeft"], "rad", "Phases of the left track"),
        _array("phaseRight", road["phaseRight"], "rad", "Phases of the right track"),
        "  end RoadSample;\n",
        END,
    ])


def replace_section(text: str, new: str) -> str:
    """`text` with its generated road section replaced by `new`."""
    return generated.replace_section(text, new, BEGIN, END)


def plot(road: dict, output: Path) -> None:
    """The four wheel inputs over DURATION."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.linspace(0, DURATION, 6001)
    heights = wheel_heights(road, t)
    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for i, (axis, side) in enumerate(zip(axes, ("left", "right"))):
        axis.plot(t, heights[i] * 100, label=f"front {side}")
        axis.plot(t, heights[i + 2] * 100, "--", label=f"rear {side} (delayed by {WHEELBASE / SPEED:.3f} s)")
        axis.set_ylabel("road height [cm]")
        axis.grid(True, alpha=0.3)
        axis.legend(loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Road: filtered white noise, peak {PEAK * 100:.1f} cm, {SPEED * 3.6:.0f} km/h")
    fig.tight_layout()
    fig.savefig(output, dpi=120)


def main(argv=None) -> int:
    """Rewrite (or check) Car.RoadSample; optionally plot the road."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--check", action="store_true", help="exit 1 if Car.mph differs from the seed's road")
    parser.add_argument("--plot", type=Path, help="write a figure of the four wheel inputs")
    args = parser.parse_args(argv)
    text = CAR.read_text()
    new = replace_section(text, section(args.seed))
    if args.check:
        if new != text:
            print(f"{CAR} is out of date: run python {Path(__file__).name} --seed {args.seed}", file=sys.stderr)
            return 1
    elif new != text:
        CAR.write_text(new)
        print(f"wrote the road of seed {args.seed} into {CAR}")
    if args.plot:
        plot(scaled(draw(args.seed)), args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
