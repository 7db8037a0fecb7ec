"""`StructuredDAE`: the index-1 system handed from the structure stage to codegen."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..flat import FlatEquation, FlatModel, FlatVariable


@dataclass(frozen=True)
class Layout:
    """How the unknowns of the index-1 system map onto the solver's y and y'."""

    y: tuple[object, ...]
    """Symbols of y: states first (declaration order), then algebraics."""
    differential: tuple[bool, ...]
    """y[i] has its derivative in the system (it is a state)."""
    derivative_index: dict[object, int]
    """Derivative symbol of a state -> index of that state in y (its value is y'[i])."""
    dummy_derivatives: tuple[object, ...]
    """Derivative symbols made algebraic by the dummy-derivative method (at the start, for state sets)."""
    state_sets: tuple = ()
    """`statesets.StateSetSpec` of the groups whose choice the runtime makes: every symbol of their
    pairs is in y (a state when its pair is not a dummy), none of them is in `derivative_index`."""

    @property
    def states(self) -> list[object]:
        return [s for s, d in zip(self.y, self.differential) if d]

    @property
    def algebraics(self) -> list[object]:
        return [s for s, d in zip(self.y, self.differential) if not d]

    @property
    def n_set_rows(self) -> int:
        """Rows the runtime appends to F for the state sets (y has this many more components than
        the system has equations)."""
        return sum(spec.n_links for spec in self.state_sets)

    def set_members(self) -> set:
        """Every symbol of the state sets' pairs."""
        return {symbol for spec in self.state_sets for pair in spec.pairs for symbol in pair}

    def solved_symbols(self) -> list[object]:
        """Unknowns when states are known: algebraics, then state derivatives (for a state set's
        states, der(w) is a component of y, and the set's rows give y'_w from it)."""
        by_state = sorted(self.derivative_index.items(), key=lambda item: item[1])
        return self.algebraics + [symbol for symbol, _ in by_state]


@dataclass(frozen=True)
class InitProblem:
    """The initialization problem: F = 0 plus `equations`, with `fixed` states held at start."""

    equations: tuple[FlatEquation, ...]
    """Initial equations and fixed starts of non-states, as residuals."""
    fixed: tuple[int, ...]
    """Indices into y of states held at their start value."""
    chosen: tuple[str, ...] = ()
    """States fixed to their start value because the problem was under-determined (SPEC §1.7)."""
    zero_start: tuple[str, ...] = ()
    """States fixed at 0 for lack of a start value (warned)."""
    guessed: tuple[str, ...] = ()
    """Algebraic variables whose start value serves as the Newton guess."""
    redundant: tuple[str, ...] = ()
    """Initial conditions left out because the others already determine what they fix, as
    `equation [origin]` (consistent with the others at the default parameters, warned ES021)."""


@dataclass(frozen=True)
class Differentiation:
    """One equation that index reduction differentiated."""

    equation: FlatEquation
    times: int


@dataclass(frozen=True)
class StructuredDAE:
    """An index-1 DAE: equations over y, y', parameters and inputs, with the analysis behind it."""

    flat: FlatModel
    """The flat model it came from."""
    aliases: dict
    """Eliminated name -> `alias.Alias`."""
    variables: dict[str, FlatVariable]
    """Flat variables with attributes moved to alias representatives."""
    equations: tuple[FlatEquation, ...]
    """Index-1 residuals: original (alias-substituted) then differentiated equations."""
    layout: Layout
    index: int
    """Structural index of the flat model before reduction."""
    differentiated: tuple[Differentiation, ...]
    blocks: tuple = ()
    """BLT blocks (`blt.Block`) of the system solved for algebraics and state derivatives."""
    torn: tuple = ()
    """`tearing.Tearing` of each nonlinear algebraic loop."""
    init: InitProblem = field(default_factory=lambda: InitProblem((), ()))
    state_groups: tuple = ()
    """Candidate groups for dynamic state selection (`dummy.Group`)."""
    selection_context: object = field(default=None, compare=False, repr=False)
    """What index reduction fixed (`analyze.SelectionContext`): the report and benchmarks read it."""
    explicit: tuple = ()
    """`explicit.Solved` of each algebraic unknown solved in closed form and removed from the
    system (`explicit.eliminate_explicit`), in BLT order; its value is also in `aliases`."""
    block_kinds: tuple[str, ...] = ()
    """Per block of `blocks`: `explicit` (one equation, linear in its unknown with a coefficient
    free of unknowns), `nonlinear` (one equation solved by iteration), `linear` (a linear
    system of several equations) or `torn` (a nonlinear loop, in `torn`)."""

    def pretty(self) -> str:
        """The decisions of the structure stage as text: index, states, dummy derivatives,
        state-selection groups, the BLT blocks and the initialization (the golden files of
        tests/compiler/structure/goldens and `mph check --format structure`)."""
        from .pretty import render

        return render(self)
