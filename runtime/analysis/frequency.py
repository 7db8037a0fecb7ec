"""Frequency response of a linearization, and the steady state of a model.

For x' = A x + B u, y = C x + D u the transfer matrix is G(s) = C (sI - A)^-1 B + D; the
response at s = j*omega is computed by one complex solve per frequency (no conversion to a
polynomial transfer function, whose coefficients lose digits for stiff systems), so Bode
and Nyquist data are as accurate as A, B, C, D. Poles are the eigenvalues of A; zeros,
step responses and scipy objects come from `scipy.signal` (and python-control objects
from `control` when it is installed).

Steady state: der(x) = 0 with constant inputs is F(t, y, 0, p, u) = 0 for every component
of y (a square system for an index-1 DAE whose Jacobian dF/dy is then nonsingular). It is
solved by damped Newton from the consistent initial point; when that fails, by Newton
homotopy H(y, s) = F(y) - (1 - s) F(y_0) (Allgower & Georg, ch. 1) from the same point, and
last from the state a simulation over the experiment reaches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class SteadyStateError(ValueError):
    """No equilibrium found."""


@dataclass(frozen=True)
class Bode:
    """Frequency response data: omega [rad/s], magnitude |G| (absolute), phase [degrees, unwrapped]."""

    omega: np.ndarray
    magnitude: np.ndarray
    phase: np.ndarray
    response: np.ndarray
    """G(j omega), complex."""

    @property
    def magnitude_db(self) -> np.ndarray:
        return 20 * np.log10(self.magnitude)


def transfer(lin, s: np.ndarray, input: int = 0, output: int = 0) -> np.ndarray:
    """G(s)[output, input] at each complex s: C (sI - A)^-1 B + D by a solve per s."""
    A, B, C, D = lin.A, lin.B, lin.C, lin.D
    _check_channel(lin, input, output)
    n = A.shape[0]
    b, c = B[:, input], C[output, :]
    eye = np.eye(n)
    return np.array([c @ np.linalg.solve(si * eye - A, b) + D[output, input] if n else D[output, input]
                     for si in np.atleast_1d(s)], dtype=complex)


def _check_channel(lin, input: int, output: int) -> None:
    if not lin.B.shape[1]:
        raise ValueError("the linearization has no inputs (top-level `input`s): no frequency response")
    if not lin.C.shape[0]:
        raise ValueError("the linearization has no outputs (top-level `output`s or outputs=[...])")
    if not 0 <= input < lin.B.shape[1] or not 0 <= output < lin.C.shape[0]:
        raise ValueError(f"input {input} / output {output} out of range: {lin.B.shape[1]} inputs, "
                         f"{lin.C.shape[0]} outputs")


def default_frequencies(lin, points: int = 400) -> np.ndarray:
    """A log grid two decades either side of the poles' magnitudes (1e-2..1e2 rad/s without poles)."""
    magnitudes = np.abs(lin.eigenvalues)
    magnitudes = magnitudes[magnitudes > 0]
    lo, hi = (magnitudes.min() / 100, magnitudes.max() * 100) if magnitudes.size else (1e-2, 1e2)
    return np.logspace(np.log10(lo), np.log10(hi), points)


def bode(lin, omega=None, input: int = 0, output: int = 0) -> Bode:
    """Magnitude and unwrapped phase (degrees) of G(j omega)."""
    omega = default_frequencies(lin) if omega is None else np.asarray(omega, float)
    g = transfer(lin, 1j * omega, input, output)
    return Bode(omega, np.abs(g), np.degrees(np.unwrap(np.angle(g))), g)


def to_scipy(lin):
    """The linearization as a `scipy.signal.StateSpace`."""
    from scipy import signal

    return signal.StateSpace(lin.A, lin.B, lin.C, lin.D)


def to_control(lin):
    """The linearization as a python-control `StateSpace` (needs `pip install control`)."""
    try:
        import control
    except ImportError:
        raise ImportError("python-control is not installed: pip install control") from None
    return control.ss(lin.A, lin.B, lin.C, lin.D, states=list(lin.states), inputs=list(lin.inputs),
                      outputs=list(lin.outputs))


def zeros(lin, input: int = 0, output: int = 0) -> np.ndarray:
    """Transmission zeros of the channel input -> output: the finite generalized eigenvalues of the
    Rosenbrock pencil [[A, b], [c, d]] - s [[I, 0], [0, 0]] (Emami-Naeini & Van Dooren, Automatica
    18, 1982), which unlike the roots of a computed numerator gives no spurious huge zeros."""
    import scipy.linalg

    _check_channel(lin, input, output)
    n = lin.A.shape[0]
    M = np.block([[lin.A, lin.B[:, [input]]], [lin.C[[output], :], lin.D[[output]][:, [input]]]])
    N = np.zeros_like(M)
    N[:n, :n] = np.eye(n)
    alpha, beta = scipy.linalg.eigvals(M, N, homogeneous_eigvals=True)
    scale = max(1.0, float(np.max(np.abs(M))))
    finite = np.abs(beta) > 1e-10 * np.abs(alpha) / scale
    return np.sort_complex(alpha[finite] / beta[finite])


def step(lin, t=None, input: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) of the response to a unit step of `input` from the linearization point (deviations);
    y has one row per output. Without `t`: 7 time constants of the slowest pole."""
    from scipy import signal

    _check_channel(lin, input, 0)
    if t is None:
        rates = np.abs(lin.eigenvalues.real)
        rates = rates[rates > 0]
        t = np.linspace(0.0, 7.0 / rates.min() if rates.size else 10.0, 1000)
    t = np.asarray(t, float)
    system = signal.StateSpace(lin.A, lin.B[:, [input]], lin.C, lin.D[:, [input]])
    times, y, _ = signal.lsim(system, np.ones(len(t)), t)
    return np.asarray(times), np.atleast_2d(np.asarray(y).T).reshape(lin.C.shape[0], len(t))


def plot(lin, kind: str, file=None, omega=None, input: int = 0, output: int = 0):
    """A Bode (magnitude in dB and phase), Nyquist or step plot; saved to `file` when given."""
    import matplotlib  # optional, only for plots (as SimulationResult.plot)

    if file is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    title = f"{lin.inputs[input] if lin.inputs else 'u'} -> {lin.outputs[output] if lin.outputs else 'y'}"
    if kind == "bode":
        data = bode(lin, omega, input, output)
        figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
        top.semilogx(data.omega, data.magnitude_db)
        top.set_ylabel("magnitude [dB]")
        bottom.semilogx(data.omega, data.phase)
        bottom.set_ylabel("phase [deg]")
        bottom.set_xlabel("omega [rad/s]")
        top.set_title(f"Bode: {title}")
        for axes in (top, bottom):
            axes.grid(True, which="both", alpha=0.3)
    elif kind == "nyquist":
        data = bode(lin, omega, input, output)
        figure, axes = plt.subplots(figsize=(6, 6))
        axes.plot(data.response.real, data.response.imag, label="omega > 0")
        axes.plot(data.response.real, -data.response.imag, "--", label="omega < 0")
        axes.plot([-1], [0], "r+")
        axes.set_xlabel("Re G")
        axes.set_ylabel("Im G")
        axes.set_title(f"Nyquist: {title}")
        axes.legend()
    else:
        t, y = step(lin, None, input)
        figure, axes = plt.subplots(figsize=(7, 4))
        for k, row in enumerate(y):
            axes.plot(t, row, label=lin.outputs[k] if k < len(lin.outputs) else f"y{k}")
        axes.set_xlabel("t [s]")
        axes.set_title(f"step of {lin.inputs[input] if lin.inputs else 'u'}")
        axes.legend()
    figure.tight_layout()
    if file is not None:
        figure.savefig(file, dpi=120)
    return figure


# ---- steady state ---------------------------------------------------------------------------------
def steady_state(system, settings, t: float | None = None) -> dict[str, float]:
    """Every variable's value at the equilibrium der(x) = 0 (module docstring)."""
    from ..initialization import InitializationError, damped_newton, homotopy, initialize
    from ..simulate import input_function, resolve_params
    from .linearize import named_values

    from .runs import run_once

    at = settings.t1 if t is None else float(t)
    p = resolve_params(system, settings.params)
    u = input_function(system, settings.inputs)(at)
    yp = np.zeros(system.n)
    try:
        y0, _ = initialize(system, at, p, u, simplified=system.simplified)
    except InitializationError:
        y0 = np.asarray(system.y0, float)

    def fun(y):
        return np.asarray(system.residual(at, y, yp, p, u), float)

    def jac(y):
        return system.jac_matrices(at, y, yp, p, u)[0].tocsc()

    weights = 1e-10 * (np.abs(y0) + np.asarray(system.nominal, float))
    for start in (y0, None):
        if start is None:  # last: from where a simulation over the experiment ends
            result = run_once(system, settings, {})
            if result.status == "failed" or not len(result.t):
                break
            start = np.array([result[name][-1] for name in system.names])
        for method in (damped_newton, homotopy):
            y, ok = method(fun, jac, start, weights)
            if ok:
                return named_values(system, y, yp, p, at, u)
    raise SteadyStateError(f"no steady state found at t = {at:g}: Newton and homotopy on F(t, y, 0) = 0 failed "
                           "(the model may have no equilibrium for these inputs, e.g. a free integrator)")
