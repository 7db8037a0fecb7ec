"""Dynamic state selection at run time, by the runtime alone (Mattsson & Soederlind 1993, sec. 5).

A `StateSet` (runtime/system.py) keeps every candidate state w and its
derivative der(w) in y; the choice of dummies decides which pairs add the
row y[der(w)] - y'[w] = 0 to F. `realise` composes the generated F and its
Jacobian with the rows of a choice. After each step `SelectionMonitor`
compares the chosen columns of each level's matrix dG/dz with the best
columns (`choose_dummies`: QR with column pivoting); when their smallest
singular value falls below `SWITCH_RATIO` times the best's, the system with
the best choice replaces the current one and the integrator goes on, its
history unchanged (every component of y is the same quantity under every
choice). No compiler is involved: a model written by `mph compile` switches
the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .system import DAESystem, SparsityPattern, StateSet, choose_dummies

SWITCH_RATIO = 0.1  # choose again when one exchange of columns would grow |det| of a chosen block 10-fold
FUTILE_FACTOR = 0.5  # after a check that found no better choice, check again below this times its quality
FUTILE_STEPS = 10  # ... or after this many steps


@dataclass(frozen=True)
class Core:
    """The generated functions and patterns of a system with state sets, before the rows of a choice."""

    residual: object
    jacobian: object
    jac_y_pattern: SparsityPattern
    jac_yp_pattern: SparsityPattern
    differential: np.ndarray
    """Bool per y component: states outside the state sets."""


def realise(system: DAESystem, selection: tuple | None = None, core: Core | None = None) -> DAESystem:
    """`system` with the rows of `selection` (per set: bool per pair, True = dummy; default: the
    compiler's choice) appended to F and its Jacobian, and its differential components set."""
    if not system.state_sets:
        return system
    core = core or system.core or Core(system.residual, system.jacobian, system.jac_y_pattern,
                                                           system.jac_yp_pattern, np.asarray(system.differential))
    if selection is None:
        selection = tuple(_as_mask(s, s.dummies) for s in system.state_sets)
    n = system.n
    n_core = n - sum(s.n_links for s in system.state_sets)
    d_cols, w_cols, (link_y, link_yp), values = _links(system.state_sets, selection, n_core, n)
    core_residual, core_jacobian = core.residual, core.jacobian

    def residual(t, y, yp, p, u):
        return np.concatenate((core_residual(t, y, yp, p, u), y[d_cols] - yp[w_cols]))

    def jacobian(t, y, yp, p, u):
        jy, jyp = core_jacobian(t, y, yp, p, u)
        return np.concatenate((jy, values[0])), np.concatenate((jyp, values[1]))

    differential = np.array(core.differential, dtype=bool)
    for state_set in system.state_sets:
        differential[state_set.pairs[:, 0]] = False
    differential[w_cols] = True
    realised = replace(
        system, residual=residual, jacobian=jacobian, differential=differential, selection=selection, core=core,
        jac_y_pattern=_stacked(core.jac_y_pattern, link_y, n),
        jac_yp_pattern=_stacked(core.jac_yp_pattern, link_yp, n))
    return realised


def _as_mask(state_set: StateSet, dummies) -> np.ndarray:
    mask = np.zeros(len(state_set.pairs), dtype=bool)
    mask[np.asarray(dummies, dtype=int)] = True
    return mask


def _links(sets, selection, n_core: int, n: int):
    """Columns read by the rows of a choice, their superset patterns and their constant values.

    The patterns hold, for each row of a set, every pair of that set (so they do not depend on
    the choice); the values are 1 at y[der(w)] and -1 at y'[w] of the row's pair, 0 elsewhere."""
    d_cols, w_cols = [], []
    rows_y, cols_y, rows_yp, cols_yp, values_y, values_yp = [], [], [], [], [], []
    row = n_core
    for state_set, dummies in zip(sets, selection):
        states = np.flatnonzero(~np.asarray(dummies, bool))
        for pair in states:
            for q in range(len(state_set.pairs)):
                rows_y.append(row)
                cols_y.append(state_set.pairs[q, 1])
                values_y.append(1.0 if q == pair else 0.0)
                rows_yp.append(row)
                cols_yp.append(state_set.pairs[q, 0])
                values_yp.append(-1.0 if q == pair else 0.0)
            d_cols.append(state_set.pairs[pair, 1])
            w_cols.append(state_set.pairs[pair, 0])
            row += 1
    assert row == n, "a state set's choice must add exactly its n_links rows"
    as_int = lambda values: np.array(values, dtype=np.int64)  # noqa: E731
    patterns = ((as_int(rows_y), as_int(cols_y)), (as_int(rows_yp), as_int(cols_yp)))
    return as_int(d_cols), as_int(w_cols), patterns, (np.array(values_y), np.array(values_yp))


def _stacked(pattern: SparsityPattern, extra: tuple, n: int) -> SparsityPattern:
    rows = np.concatenate((np.asarray(pattern.rows, np.int64), extra[0]))
    cols = np.concatenate((np.asarray(pattern.cols, np.int64), extra[1]))
    return SparsityPattern(rows, cols, (n, n))


# ---------------------------------------------------------------- the run-time choice

@dataclass(frozen=True)
class _Entries:
    """Where the entries dF[levels rows]/dy[der(w) of every pair] sit in the dF/dy values."""

    rows: tuple
    """Per level: its residual rows, as given."""
    positions: np.ndarray
    """Positions in the dF/dy value array."""
    local_rows: np.ndarray
    """Row in the stacked level rows, per position."""
    local_pairs: np.ndarray
    """Pair index, per position."""


def _entries(system: DAESystem) -> list[_Entries]:
    cached = getattr(system, "_selection_entries", None)
    if cached is not None:
        return cached
    pattern = system.jac_y_pattern
    result = []
    for state_set in system.state_sets:
        stacked = np.concatenate([np.asarray(rows, dtype=np.int64) for rows in state_set.levels])
        row_of = {int(r): i for i, r in enumerate(stacked)}
        pair_of = {int(c): q for q, c in enumerate(state_set.pairs[:, 1])}
        found = [(k, row_of[r], pair_of[c]) for k, (r, c) in enumerate(zip(pattern.rows, pattern.cols))
                 if int(r) in row_of and int(c) in pair_of]
        positions, local_rows, local_pairs = (np.array(v, dtype=np.int64) for v in zip(*found)) if found \
            else (np.zeros(0, np.int64),) * 3
        result.append(_Entries(tuple(state_set.levels), positions, local_rows, local_pairs))
    system._selection_entries = result
    return result


def _set_matrix(entries: _Entries, state_set: StateSet, jy: np.ndarray) -> np.ndarray:
    """dF[all level rows]/dy[der(w)] for every pair, dense."""
    H = np.zeros((sum(len(r) for r in entries.rows), len(state_set.pairs)))
    np.add.at(H, (entries.local_rows, entries.local_pairs), jy[entries.positions])
    return H


def best_choice(state_set: StateSet, H: np.ndarray) -> np.ndarray:
    """Bool per pair, True = dummy: Mattsson & Soederlind's selection level by level on `H`
    (the rows of all levels stacked), each level by `choose_dummies`."""
    dummies = np.zeros(len(state_set.pairs), dtype=bool)
    candidates = list(state_set.candidates)
    first = 0
    for rows in state_set.levels:
        m = len(rows)
        picked = _choose_level(state_set, H[first:first + m], candidates, m)
        dummies[picked] = True
        candidates = [int(state_set.below[q]) for q in picked if state_set.below[q] >= 0]
        first += m
    return dummies


def _choose_level(state_set: StateSet, H_level: np.ndarray, candidates: list[int], m: int) -> list[int]:
    order = sorted(candidates, key=lambda q: (int(state_set.rank[q]), q))
    classes: dict[int, list[int]] = {}
    for position, q in enumerate(order):
        classes.setdefault(int(state_set.rank[q]), []).append(position)
    columns = choose_dummies(H_level[:, order], [classes[k] for k in sorted(classes)], m)
    if len(columns) < m:  # numerically singular everywhere: keep structure, take the first in order
        columns += [p for p in range(len(order)) if p not in columns][:m - len(columns)]
    return [order[p] for p in columns]


def quality(state_set: StateSet, H: np.ndarray, dummies: np.ndarray) -> float:
    """1 / the largest factor by which exchanging one chosen column for another candidate would grow
    |det| of a level's chosen block, worst over the levels (1 or more: no exchange helps).

    With B the chosen columns and N the other candidates of a level, S = B^-1 N and exchanging
    chosen column i for candidate j multiplies det(B) by S_ij (Cramer's rule; the basis exchange
    of Goreinov et al.'s maximal-volume choice). One small LU per level, where the best choice
    itself needs a pivoted QR per class: the check runs after every step, the choice rarely.
    """
    worst = np.inf
    candidates = list(state_set.candidates)
    first = 0
    for rows in state_set.levels:
        m = len(rows)
        chosen = [q for q in candidates if dummies[q]]
        others = [q for q in candidates if not dummies[q]]
        worst = min(worst, _exchange_quality(H[first:first + m], chosen, others))
        candidates = [int(state_set.below[q]) for q in chosen if state_set.below[q] >= 0]
        first += m
    return float(worst)


def _exchange_quality(block: np.ndarray, chosen: list[int], others: list[int]) -> float:
    if not others or not chosen:
        return np.inf
    B = block[:, chosen]
    if B.shape == (1, 1):
        pivot = abs(float(B[0, 0]))
        largest = float(np.max(np.abs(block[0, others])))
        return pivot / largest if largest > 0 else np.inf
    try:
        S = np.linalg.solve(B, block[:, others])  # LAPACK gesv: cheaper than scipy's wrappers at these sizes
    except np.linalg.LinAlgError:
        return 0.0
    largest = float(np.max(np.abs(S)))
    return 1.0 / largest if np.isfinite(largest) and largest > 0 else (0.0 if not np.isfinite(largest) else np.inf)


class SelectionMonitor:
    """Checks the choice after every accepted step and proposes the system with a better one.

    A check that finds the choice poor but no better one (stateSelect priorities keep it) is
    repeated only once the quality has fallen to `FUTILE_FACTOR` of it or after `FUTILE_STEPS`.
    """

    def __init__(self) -> None:
        self.futile_quality = 0.0
        self.steps_since_futile = 0
        self.switches = 0

    def check(self, system: DAESystem, t, y, yp, p, u) -> DAESystem | None:
        """The system with a better choice at this point, or None to keep `system`."""
        if not system.state_sets:
            return None
        jy = np.asarray(system.jacobian(t, y, yp, p, u)[0], dtype=float)
        if not np.all(np.isfinite(jy)):
            return None
        matrices = [_set_matrix(e, s, jy) for e, s in zip(_entries(system), system.state_sets)]
        worst = min(quality(s, H, d) for s, H, d in zip(system.state_sets, matrices, system.selection))
        self.steps_since_futile += 1
        futile = self.futile_quality > 0 and worst >= FUTILE_FACTOR * self.futile_quality
        if worst >= SWITCH_RATIO or (futile and self.steps_since_futile < FUTILE_STEPS):
            return None
        selection = tuple(best_choice(s, H) for s, H in zip(system.state_sets, matrices))
        if all(np.array_equal(a, b) for a, b in zip(selection, system.selection)):
            self.futile_quality, self.steps_since_futile = worst, 0
            return None
        self.futile_quality = 0.0
        self.switches += 1
        switched = realise(system, selection)
        switched._selection_entries = _entries(system)  # same core pattern: the positions carry over
        return switched
