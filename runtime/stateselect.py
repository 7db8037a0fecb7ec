"""Dynamic state selection at run time (Mattsson & Soederlind 1993, sec. 5).

The dummy derivatives chosen at the start are valid only while the block
dG/d(dummies) of each group stays nonsingular. After each step the chosen
columns of the group Jacobian are compared with the best columns (QR with
column pivoting, as the compiler chose them): when their smallest singular value falls
below `SWITCH_RATIO` times the best's, the compiler's `reselect` callback is
asked for the system with dummies chosen at the current point, and the
integration restarts on it from the same (t, y, y'), mapped by name.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg

from .initialization import initialize
from .system import DAESystem

SWITCH_RATIO = 0.1  # ask for a new selection when the chosen block is this much worse than the best


@dataclass(frozen=True)
class _GroupEntries:
    """Where the entries of one group's matrix H sit in the Jacobian value arrays."""

    shape: tuple[int, int]
    from_y: tuple[np.ndarray, np.ndarray, np.ndarray]
    """(positions in the dF/dy values, H rows, H columns)."""
    from_yp: tuple[np.ndarray, np.ndarray, np.ndarray]
    chosen: list[int]


def _entries(system: DAESystem) -> list[_GroupEntries]:
    """Per group, the Jacobian value positions of H (computed once per system)."""
    cached = getattr(system, "_group_entries", None)
    if cached is not None:
        return cached
    result = []
    for group in system.state_groups:
        row_of = {r: i for i, r in enumerate(group["rows"])}
        found = {"y": ([], [], []), "yp": ([], [], [])}
        for kind, pattern in (("y", system.jac_y_pattern), ("yp", system.jac_yp_pattern)):
            col_of = {index: j for j, (k, index) in enumerate(group["columns"]) if k == kind}
            for position, (r, c) in enumerate(zip(pattern.rows, pattern.cols)):
                if r in row_of and c in col_of:
                    for bucket, value in zip(found[kind], (position, row_of[r], col_of[c])):
                        bucket.append(value)
        as_arrays = {k: tuple(np.array(b, dtype=int) for b in v) for k, v in found.items()}
        result.append(_GroupEntries((len(group["rows"]), len(group["columns"])), as_arrays["y"],
                                    as_arrays["yp"], list(group["chosen"])))
    system._group_entries = result
    return result


def _group_matrix(entries: _GroupEntries, jy: np.ndarray, jyp: np.ndarray) -> np.ndarray:
    H = np.zeros(entries.shape)
    for values, (positions, rows, cols) in ((jy, entries.from_y), (jyp, entries.from_yp)):
        np.add.at(H, (rows, cols), values[positions])
    return H


def selection_quality(system: DAESystem, t, y, yp, p, u) -> float:
    """Worst, over the groups, of sigma_min(chosen columns) / sigma_min(best columns) (1 = optimal)."""
    if not system.state_groups:
        return 1.0
    jy, jyp = (np.asarray(v, float) for v in system.jacobian(t, y, yp, p, u))
    worst = 1.0
    for entries in _entries(system):
        H = _group_matrix(entries, jy, jyp)
        if not np.all(np.isfinite(H)):
            continue
        worst = min(worst, _ratio(H, entries.chosen))
    return worst


def _ratio(H: np.ndarray, chosen: list[int]) -> float:
    """sigma_min of the chosen columns over that of the best columns (pivoted QR), as the compiler chose."""
    m = len(chosen)
    if m == 1 and H.shape[0] == 1:  # the common case (one constraint): compare the entries directly
        best = float(np.max(np.abs(H)))
        return abs(float(H[0, chosen[0]])) / best if best > 0 else 1.0
    _, _, pivots = scipy.linalg.qr(H, pivoting=True, mode="economic")
    best = _sigma_min(H[:, pivots[:m]])
    return _sigma_min(H[:, chosen]) / best if best > 0 else 1.0


def _sigma_min(block: np.ndarray) -> float:
    if block.size == 0:
        return 1.0
    return float(np.linalg.svd(block, compute_uv=False)[-1])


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
class LayoutMap:
    """Maps (y, y') of one system onto the layout of another with the same variables (by name).

    Systems of two dummy choices can differ in which algebraics they compute in closed form
    (outputs) rather than carry in y: a destination y missing from the source y is then read
    from the source's outputs (`apply` with `t`, `p`, `u`).
    """

    source_of_y: np.ndarray
    """For each destination y: index into the stacked source [y; y'], or -1 (unknown: 0)."""
    source_of_yp: np.ndarray
    from_outputs: tuple = ()
    """(destination y index, source output index) of destination unknowns the source computes."""
    outputs: object = None
    """The source's `outputs(t, y, yp, p, u)`."""

    @classmethod
    def between(cls, src: DAESystem, dst: DAESystem) -> "LayoutMap":
        n = src.n
        where = {name: i for i, name in enumerate(src.names)}
        for i in np.flatnonzero(src.differential):
            where[f"der({src.names[i]})"] = n + i
        of_y = np.array([where.get(name, -1) for name in dst.names], dtype=int)
        of_yp = np.array([where.get(f"der({name})", -1) for name in dst.names], dtype=int)
        output_index = {name: k for k, name in enumerate(src.output_names or ())}
        from_outputs = tuple((i, output_index[dst.names[i]]) for i in np.flatnonzero(of_y < 0)
                             if dst.names[i] in output_index)
        return cls(of_y, of_yp, from_outputs, src.outputs if from_outputs else None)

    def apply(self, y: np.ndarray, yp: np.ndarray, t=None, p=None, u=None) -> tuple[np.ndarray, np.ndarray]:
        """Destination (y, y') from source values (1-D, or 2-D with one column per time `t`);
        `u` is the input function of time."""
        stacked = np.concatenate([y, yp], axis=0)
        padded = np.concatenate([stacked, np.zeros((1,) + stacked.shape[1:])], axis=0)
        y_dst, yp_dst = padded[self.source_of_y], padded[self.source_of_yp]
        if self.from_outputs and t is not None:
            rows = [i for i, _ in self.from_outputs]
            picks = [k for _, k in self.from_outputs]
            if np.ndim(y) == 1:
                y_dst[rows] = np.asarray(self.outputs(t, y, yp, p, u(t)))[picks]
            else:
                for c, tc in enumerate(np.atleast_1d(t)):
                    y_dst[rows, c] = np.asarray(self.outputs(tc, y[:, c], yp[:, c], p, u(tc)))[picks]
        return y_dst, yp_dst


def switch_system(system: DAESystem, t: float, y, yp, p, u):
    """(new system, consistent y, y') with dummies chosen at this point, or None if the choice stands."""
    if system.reselect is None:
        return None
    values = named_values(system, y, yp, p, t, u)
    new = system.reselect(values)
    if new is None:
        return None
    y_new, yp_new = LayoutMap.between(system, new).apply(np.asarray(y, float), np.asarray(yp, float),
                                                         t, p, lambda _: u)
    held = replace(new, y0=y_new, yp0=yp_new, fixed=np.array(new.differential, bool), init_residual=None,
                   init_jacobian=None, start_values=None, refine_start=None)
    y_new, yp_new = initialize(held, t, p, u)
    return new, y_new, yp_new
