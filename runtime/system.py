"""`DAESystem`: the contract between the compiler and the runtime.

The compiler produces, and the solvers consume, an index-1 implicit DAE

    F(t, y, y', p) = 0,      y in R^n, p in R^np,

with the sparse Jacobians dF/dy and dF/dy' in fixed patterns (the Newton
matrix of BDF is dF/dy + cj*dF/dy', Radau's real and complex blocks use
the same two matrices with other cj). Components of y whose derivative
appears in F are *differential* (`differential[i]`); the rest are
algebraic. This module imports numpy and scipy only, so a compiled model
runs without sympy, the parser or the compiler.

Everything a caller needs to give names to numbers lives here too: the
names of y and p, the outputs map (aliases and derived variables as
functions of t, y, y', p), external inputs, event indicators and asserts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.sparse as sp

ResidualFn = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""F(t, y, yp, p, u) -> residual vector of length n (u: external inputs at t)."""
JacobianFn = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""(t, y, yp, p, u) -> (values of dF/dy in `jac_y_pattern`, values of dF/dyp in `jac_yp_pattern`)."""


@dataclass(frozen=True)
class SparsityPattern:
    """A fixed sparsity pattern in coordinate form; values come in this order."""

    rows: np.ndarray
    cols: np.ndarray
    shape: tuple[int, int]

    def matrix(self, values: np.ndarray) -> sp.csc_matrix:
        """The sparse matrix with `values` at the pattern's positions."""
        return sp.csc_matrix((values, (self.rows, self.cols)), shape=self.shape)


@dataclass(frozen=True)
class ParameterJacobian:
    """dF/dp and d(initial equations)/dp, exact (generated symbolically), for forward sensitivities.

    Columns index p (the discrete variables at its end have none); values come in the order of
    the patterns, as for the other Jacobians.
    """

    values: JacobianFn
    """(t, y, yp, p, u) -> values of dF/dp in `pattern`."""
    pattern: SparsityPattern
    init_values: Callable | None = None
    """(t, y, yp, p, u) -> values of d(init_residual)/dp in `init_pattern`."""
    init_pattern: SparsityPattern | None = None


@dataclass(frozen=True)
class EventIndicator:
    """One zero-crossing function g_k(t, y, y', p, u); an event when its sign changes."""

    description: str
    """The relation as written, e.g. `h < 0`."""
    location: str = ""
    """`file:line:col` of the relation in the model source."""


RANK_RTOL = 1e-9
"""A pivot below RANK_RTOL * max(1, |H|) counts as zero in `choose_dummies`."""
PREFERENCE_RATIO = 0.1
"""`choose_dummies` keeps to the stateSelect classes while their best pivot is this fraction of the best overall."""


def choose_dummies(H: np.ndarray, classes: list[list[int]], m: int) -> list[int]:
    """Columns of H (m x n) to make dummy derivatives: the rule of a state set's choice.

    Mattsson & Soederlind (1993), sec. 3, step 2: choose m columns of H = dG/dz
    that form a nonsingular submatrix. Columns are taken one at a time, each the
    column with the largest part not yet spanned by the chosen ones (QR with
    column pivoting, Golub & Van Loan, 5.4.1). Columns come in `classes`
    (stateSelect tiers, derivative order, priority: the earlier class is made
    dummy first); a column of a later class is taken only when no earlier class
    has one of at least PREFERENCE_RATIO times the best remaining part: a
    stateSelect is a preference, not a licence for a near-singular choice (the
    rocker angle of a four-bar at its extreme position cannot stay the state).
    The compiler makes the initial choice with it and the runtime switches with
    it, so both agree. Fewer than m columns are returned when H is numerically
    rank deficient.
    """
    tol = RANK_RTOL * max(1.0, float(np.abs(H).max(initial=0.0)))
    remaining = [list(cls) for cls in classes]
    residual = np.array(H, float)
    chosen: list[int] = []
    while len(chosen) < m:
        norms = [np.linalg.norm(residual[:, cls], axis=0) if cls else np.zeros(0) for cls in remaining]
        best = max((float(v.max()) for v in norms if v.size), default=0.0)
        if best <= tol:
            break
        k = next(k for k, v in enumerate(norms) if v.size and v.max() >= PREFERENCE_RATIO * best)
        column = remaining[k].pop(int(np.argmax(norms[k])))
        chosen.append(column)
        q = residual[:, column] / np.linalg.norm(residual[:, column])
        residual -= np.outer(q, q @ residual)  # project out the chosen direction (modified Gram-Schmidt)
    return chosen


@dataclass(frozen=True)
class StateSet:
    """Candidate states among which the runtime chooses (dynamic dummy derivatives).

    Mattsson & Soederlind (1993), sec. 5, as OpenModelica's state sets: every
    candidate w and its derivative der(w) are components of y, and F reads
    der(w) from y. For the current choice, each pair (w, der(w)) whose
    derivative is not a dummy adds the row  y[der(w)] - y'[w] = 0  to F (w is
    then a state); dummy pairs add nothing (w is algebraic). The number of
    such rows is the same for every choice, so switching changes values of F
    and of its Jacobian, never its size or pattern, and the integrator goes
    on with its history: every y component stays the same physical quantity.

    The choice is made level by level (the levels of the selection algorithm):
    level 1 chooses `len(levels[0])` dummies among `candidates` by
    `choose_dummies` on dF[levels[0]]/dy[der-columns]; the candidates of the
    next level are the pairs `below` the chosen ones, and so on.
    """

    pairs: np.ndarray
    """(P, 2) ints: y index of w and y index of der(w), per pair."""
    levels: tuple
    """Per level: the residual rows G_k (ints) whose Jacobian decides; len(rows) dummies are chosen."""
    candidates: np.ndarray
    """Pair indices of the level-1 candidates."""
    below: np.ndarray
    """Per pair (w, der(w)): the index of the pair (v, w) with der(v) = w, or -1."""
    rank: np.ndarray
    """Per pair: its class (stateSelect tier, derivative order, priority); lower classes become dummies first."""
    dummies: np.ndarray
    """Pair indices chosen as dummies at the start (the compiler's choice at the start values)."""

    @property
    def n_links(self) -> int:
        """Rows this set adds to F: pairs that are not dummies."""
        return len(self.pairs) - sum(len(rows) for rows in self.levels)


@dataclass(frozen=True)
class AssertInfo:
    """One `assert(cond, message)`; violated when its indicator value is < 0."""

    message: str
    location: str = ""
    kind: str = "assert"
    """`assert` (the model's), `domain` (an argument inside its function's domain, MLS §3.7) — both
    violated when their value is < 0 — or `sign` (a denominator: violated when it changes sign)."""
    text: Callable | None = None
    """(t, y, yp, p, u) -> the message with the values at that point (`String(x)` in it), or None."""


@dataclass
class DAESystem:
    """An index-1 DAE ready to integrate. See the module docstring for the math."""

    names: list[str]
    """Names of the components of y (states first, then algebraics)."""
    differential: np.ndarray
    """Bool array: y[i]'s derivative appears in F."""
    residual: ResidualFn
    jacobian: JacobianFn
    jac_y_pattern: SparsityPattern
    jac_yp_pattern: SparsityPattern
    y0: np.ndarray
    """Start values (guesses for algebraics)."""
    yp0: np.ndarray
    """Start guesses for derivatives."""
    fixed: np.ndarray
    """Bool array: y[i] is fixed at y0[i] during consistent initialization."""
    param_names: list[str]
    p: np.ndarray
    """Default parameter values."""
    nominal: np.ndarray = field(default=None)
    """Typical magnitude of each y component (for error weights and scaling)."""
    input_names: list[str] = field(default_factory=list)
    """Top-level inputs, in the order of the u vector."""
    input_defaults: np.ndarray = field(default_factory=lambda: np.zeros(0))
    output_signals: list[str] = field(default_factory=list)
    """Top-level `output`s of the model: the outputs of a linearization."""
    output_names: list[str] = field(default_factory=list)
    """Every named variable the user can ask for (aliases, derived, parameters)."""
    outputs: Callable | None = None
    """(t, y, yp, p, u) -> array of len(output_names)."""
    event_indicators: list[EventIndicator] = field(default_factory=list)
    indicators: Callable | None = None
    """(t, y, yp, p, u) -> array of len(event_indicators)."""
    asserts: list[AssertInfo] = field(default_factory=list)
    assert_values: Callable | None = None
    """(t, y, yp, p, u) -> array of len(asserts); a value < 0 is a violation."""
    when_conditions: Callable | None = None
    """(t, y, yp, p, u, pp) -> bool per `when` branch (pp: discrete values before the event)."""
    when_actions: list = field(default_factory=list)
    """Per branch: (t, y, yp, p, u, pp) -> (y, p, terminate message or None), applied when it fires."""
    when_info: list = field(default_factory=list)
    """Per branch: {"clause": index of its `when` (elsewhen branches share it), "location": ...}."""
    next_time_event: Callable | None = None
    """(t, p) -> the first scheduled time event strictly after t (inf if none)."""
    discrete: tuple = (0, 0)
    """p[discrete[0]:discrete[1]] are the discrete variables (changed only at events)."""
    relations: tuple = (0, 0)
    """p[relations[0]:relations[1]] hold the values (1.0/0.0) of the relations of the equations,
    which change only at events; `relation_values` computes them from the current point."""
    relation_values: Callable | None = None
    """(t, y, yp, p, u) -> the relations' current values, to store into p at an event."""
    init_residual: Callable | None = None
    """(t, y, yp, p, u) -> residual of the extra initial equations (`initial equation`s,
    fixed starts not expressed by `fixed`), or None. Consistent initialization solves
    F = 0 and these together for the y not `fixed` and the y' of differential components."""
    init_jacobian: Callable | None = None
    """(t, y, yp, p, u) -> (values in `init_y_pattern`, values in `init_yp_pattern`)."""
    init_y_pattern: SparsityPattern | None = None
    init_yp_pattern: SparsityPattern | None = None
    param_update: Callable | None = None
    """p -> p with dependent parameters recomputed from the free ones (or None)."""
    start_values: Callable | None = None
    """p -> y0: start values recomputed for other parameter values (or None: use y0)."""
    refine_start: Callable | None = None
    """(t, y, yp, p, u) -> (y, yp) with guesses improved by explicit solves (or None)."""
    state_sets: list[StateSet] = field(default_factory=list)
    """Dynamic state selection (`StateSet`): `residual` and `jacobian` include the rows of the
    choice in `selection`; `runtime.stateselect` switches it by pivoting."""
    selection: tuple = ()
    """Per state set: bool array, True for the pairs that are dummies now."""
    core: object = field(default=None, repr=False, compare=False)
    """With state sets: the generated functions before the rows of a choice (`stateselect.Core`)."""
    source: str = ""
    """The generated Python source of this system."""
    experiment: dict[str, float] = field(default_factory=dict)
    equation_descriptions: list[str] = field(default_factory=list)
    """Optional: the equation behind each residual row (as written, with `file:line:col`),
    used in initialization and solver failure messages."""
    init_equation_descriptions: list[str] = field(default_factory=list)
    """Optional: the same for each row of `init_residual`."""
    consistent_linear: bool = False
    """F is linear in (y' of the differential components, algebraic y) with a constant matrix
    (parameters only): one Newton step makes an output point consistent (`runtime.projection`)."""
    delays: object = None
    """`runtime.delay.DelayBuffer` the residual reads `delay(e, d)` from, or None without delays."""
    delay_values: Callable | None = None
    """(t, y, yp, p, u) -> the current values of the delayed expressions, to record in `delays`."""
    delay_limit: Callable | None = None
    """p -> the smallest constant delay: the longest solver step that keeps delay queries in the past."""
    simplified: DAESystem | None = None
    """The same system with every `homotopy(actual, simplified)` replaced by its simplified
    argument (same y, y', p and rows), or None when the model has no homotopy. Consistent
    initialization continues from it when Newton fails on the actual equations
    (`runtime.initialization.initialize(..., simplified=...)`)."""

    jac_p: ParameterJacobian | None = None
    """dF/dp (and of the initial equations), for forward sensitivities; None if not generated."""
    structural_params: dict[str, str] = field(default_factory=dict)
    """Parameters whose values were built into the model while flattening (array sizes, `if`
    conditions, ...): name -> what needed it. Changing one needs a new compile."""

    def __post_init__(self) -> None:
        if self.nominal is None:
            self.nominal = np.ones(len(self.names))

    @property
    def n(self) -> int:
        """Size of y."""
        return len(self.names)

    def jac_matrices(self, t, y, yp, p, u) -> tuple[sp.csc_matrix, sp.csc_matrix]:
        """dF/dy and dF/dy' as sparse matrices at one point."""
        jy, jyp = self.jacobian(t, y, yp, p, u)
        return self.jac_y_pattern.matrix(jy), self.jac_yp_pattern.matrix(jyp)
