"""Linearization of an index-1 DAE about a consistent point: x' = A x + B u, y = C x + D u.

With y = (x, z) (states, algebraics) and F(t, y, y', p, u) = 0, a
perturbation satisfies  F_x' dx' + F_x dx + F_z dz + F_u du = 0.
F_x' has columns only for states, and for an index-1 system the matrix
M = [F_x'  F_z] is nonsingular, so

    [dx'; dz] = -M^{-1} (F_x dx + F_u du),

whose first n_x rows are A and B. The outputs are the named variables
asked for, each a function of (x, z, u) through the output map; their
rows come from the chain rule with dz = Z_x dx + Z_u du.
F_u and the output map are differentiated by central differences (they
are cheap and the only non-generated derivatives here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..system import DAESystem


def named_values(system: DAESystem, y, yp, p, t: float = 0.0, u=None) -> dict[str, float]:
    """Every quantity of the point by name: parameters, outputs (aliases and closed-form
    algebraics), y, and `der(x)` of states from y'."""
    values = dict(zip(system.param_names, map(float, p)))
    if system.outputs is not None and system.output_names and u is not None:
        values.update(zip(system.output_names, map(float, system.outputs(t, y, yp, p, u))))
    values.update(zip(system.names, map(float, y)))
    for i in np.flatnonzero(system.differential):
        values[f"der({system.names[i]})"] = float(yp[i])
    return values


@dataclass(frozen=True)
class Linearization:
    """The state-space matrices with the names of their rows and columns."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    t: float

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A, sorted by real part then imaginary part."""
        values = np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, dtype=complex)
        return values[np.lexsort((values.imag, values.real))]

    def poles(self) -> np.ndarray:
        """The eigenvalues of A (the poles of every channel)."""
        return self.eigenvalues

    def zeros(self, input: int = 0, output: int = 0) -> np.ndarray:
        """Transmission zeros of one channel (scipy.signal)."""
        from .frequency import zeros

        return zeros(self, input, output)

    def bode(self, omega=None, input: int = 0, output: int = 0, plot: bool = False, file=None):
        """`frequency.Bode` (omega, magnitude, phase in degrees) of one channel; with `plot` or
        `file`, also the figure (saved to `file`)."""
        from .frequency import bode, plot as draw

        if plot or file is not None:
            draw(self, "bode", file, omega, input, output)
        return bode(self, omega, input, output)

    def nyquist(self, omega=None, input: int = 0, output: int = 0, plot: bool = False, file=None):
        """(omega, G(j omega)) of one channel; with `plot` or `file`, the Nyquist plot too."""
        from .frequency import bode, plot as draw

        if plot or file is not None:
            draw(self, "nyquist", file, omega, input, output)
        data = bode(self, omega, input, output)
        return data.omega, data.response

    def step(self, t=None, input: int = 0, plot: bool = False, file=None):
        """(t, y): the outputs' response to a unit step of one input (deviations from the point)."""
        from .frequency import plot as draw, step

        if plot or file is not None:
            draw(self, "step", file, None, input)
        return step(self, t, input)

    def to_scipy(self):
        """A `scipy.signal.StateSpace`."""
        from .frequency import to_scipy

        return to_scipy(self)

    def to_control(self):
        """A python-control `StateSpace` with the names (needs python-control)."""
        from .frequency import to_control

        return to_control(self)

    def modes(self) -> list[tuple[complex, float, float]]:
        """(eigenvalue, natural frequency in rad/s, damping ratio) for each eigenvalue."""
        result = []
        for value in self.eigenvalues:
            wn = abs(value)
            zeta = -value.real / wn if wn > 0 else 1.0
            result.append((value, wn, zeta))
        return result


def linearize(system: DAESystem, t: float, y: np.ndarray, yp: np.ndarray, p: np.ndarray,
              u: np.ndarray, outputs: list[str]) -> Linearization:
    """A, B, C, D about the consistent point (t, y, yp); see the module docstring."""
    Jy, Jyp = (m.toarray() for m in system.jac_matrices(t, y, yp, p, u))
    x_idx = np.flatnonzero(system.differential)
    z_idx = np.flatnonzero(~system.differential)
    M = np.hstack([Jyp[:, x_idx], Jy[:, z_idx]])
    Fu = _input_jacobian(system, t, y, yp, p, u)
    solve = np.linalg.solve(M, -np.hstack([Jy[:, x_idx], Fu]))
    nx = len(x_idx)
    A, B = solve[:nx, :nx], solve[:nx, nx:]
    Zx, Zu = solve[nx:, :nx], solve[nx:, nx:]
    C, D = _output_rows(system, t, y, yp, p, u, outputs, x_idx, z_idx, (A, B, Zx, Zu))
    return Linearization(A, B, C, D, [system.names[i] for i in x_idx], list(system.input_names),
                         list(outputs), t)


def _input_jacobian(system, t, y, yp, p, u) -> np.ndarray:
    columns = []
    for k in range(len(u)):
        h = 1e-6 * max(1.0, abs(u[k]))
        up, um = u.copy(), u.copy()
        up[k] += h
        um[k] -= h
        columns.append((system.residual(t, y, yp, p, up) - system.residual(t, y, yp, p, um)) / (2 * h))
    return np.array(columns).T if columns else np.zeros((system.n, 0))


def _output_rows(system, t, y, yp, p, u, outputs, x_idx, z_idx, blocks):
    """Rows of C and D: each output differentiated along dx (with dz, dx') and du."""
    A, B, Zx, Zu = blocks
    nx, nu = len(x_idx), len(u)
    C, D = np.zeros((len(outputs), nx)), np.zeros((len(outputs), nu))
    directions = [(np.eye(nx)[:, j], A[:, j], Zx[:, j], np.zeros(nu)) for j in range(nx)]
    directions += [(np.zeros(nx), B[:, k], Zu[:, k], np.eye(nu)[:, k]) for k in range(nu)]
    for j, (dx, dxp, dz, du) in enumerate(directions):
        dy = np.zeros(system.n)
        dy[x_idx], dy[z_idx] = dx, dz
        dyp = np.zeros(system.n)
        dyp[x_idx] = dxp
        h = 1e-6 * max(1.0, float(np.max(np.abs(y))) if y.size else 1.0)
        plus = named_values(system, y + h * dy, yp + h * dyp, p, t, u + h * du)
        minus = named_values(system, y - h * dy, yp - h * dyp, p, t, u - h * du)
        column = [(plus[name] - minus[name]) / (2 * h) for name in outputs]
        if j < nx:
            C[:, j] = column
        else:
            D[:, j - nx] = column
    return C, D
