"""Connection sets and their equations (Modelica §9.2).

Each `connect(a, b)` pairs the scalar variables of two connectors. A connector
reference is *outside* when it names a connector of the component that writes
the `connect` (`connect(p, r.p)`: `p`), *inside* when it names a connector of
a sub-component (`r.p`). Set elements are (variable, side) pairs, so a
connector seen from inside its component and from its parent belongs to two
different sets, as in Modelica. Sets are built with union-find.

Per set:
- potential variables are made equal: each member equals the set's root (its
  source for a causal set, else the first member by name), so a set of k
  members gives k - 1 equations however many (redundant) connects formed it,
  and the result does not depend on the order of the connects; origin
  CONNECTION, detail the first `connect(a, b)` naming that member;
- flow variables sum to zero with sign +1 inside and -1 outside; origin FLOW_SUM;
- causal variables (`input`/`output`) are made equal; a set has at most one
  source (an inside `output` or an outside `input`): two are EF003;
- constants and parameters give no equation (their values are known; MLS §9.2);
  a causal, constant or parameter variable connected to one that is not is EF022
  (MLS §9.3).
- stream variables (MLS 15.2) give no equality: each component sets its own
  outflow value. `inStream(h_i)` of an inside connector is the mix of what the
  other members bring: (sum over other inside j of w_j h_j + sum over outside k
  of v_k inStream(h_k)) / (sum of the weights), w_j = max(-m_j, 0) and v_k =
  max(m_k, 0) smoothed (m the connector's flow); the stream variable of an
  outside connector is that mix too (it is what the enclosing component puts
  out). With two members the mix is the other member's value, exactly.
Flow variables of connectors that are not connected as inside connectors get
`= 0` (origin UNCONNECTED_FLOW); that includes the model's own connectors.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import symengine as se

from ..lang.diagnostics import Diagnostic, Note
from ..lang.source import Span
from . import symbolic
from .flat import FlatAssert, FlatEquation, Origin, OriginKind
from .instantiate import Instance


@dataclass(frozen=True)
class ConnectRecord:
    """One scalarised `connect(a, b)` between two connector instances."""

    a: Instance
    b: Instance
    a_inside: bool
    b_inside: bool
    component: str
    """Instance path of the component whose equation section holds the connect."""
    text: str
    """`connect(r1.n, c.p)` as written (after subscripts are evaluated)."""
    span: Span | None


@dataclass
class ConnectionResult:
    """Equations from the connection sets, diagnostics, and what the input check needs."""

    equations: list[FlatEquation]
    errors: list[Diagnostic]
    unsourced_inputs: list[Instance]
    """Inside inputs that no connection feeds (flatten checks them against bindings and equations)."""
    asserts: list[FlatAssert] = field(default_factory=list)
    """Connected constants and parameters must be equal (MLS §9.2): checked like `assert`s."""
    streams: bool = False
    """Whether any connection set carries stream variables (then `inStream` variables are defined)."""
    in_stream: dict = field(default_factory=dict)
    """Stream variable path -> `inStream` of it where it is an inside connector's (MLS 15.2); a
    variable not there is alone in its set: its `inStream` is itself."""


class _UnionFind:
    """Union-find over hashable keys, remembering first-insertion order."""

    def __init__(self) -> None:
        self.parent: dict = {}

    def add(self, key) -> None:
        self.parent.setdefault(key, key)

    def find(self, key):
        root = key
        while self.parent[root] != root:
            root = self.parent[root]
        while self.parent[key] != root:  # path compression keeps the whole pass O(N α(N))
            self.parent[key], key = root, self.parent[key]
        return root

    def union(self, a, b) -> bool:
        root_a, root_b = self.find(a), self.find(b)
        if root_a == root_b:
            return False
        self.parent[root_b] = root_a
        return True


def resolve_connections(records: list[ConnectRecord], connectors: list[tuple[Instance, str]],
                        flow_of=None, broken: set | None = None) -> ConnectionResult:
    """Equations of all connection sets, plus `= 0` for flows of unconnected connectors.

    `connectors` are the interface of every component, in declaration order:
    its connector instances and its plain `input` variables (the ones a parent
    could connect), each with the path of the component where such a connect
    would be written (the origin of its `= 0` equations). `flow_of(leaf)` is the flow variable
    of the connector holding stream variable `leaf`. `broken`: (id(record), node a, node b) of the
    connects whose overdetermined parts are not equated (`compiler.overconstrained`).
    """
    result = ConnectionResult([], [], [])
    sets = _UnionFind()
    members: dict = {}
    first_record: dict = {}
    for record in records:
        pairs = _pair_leaves(record, result.errors)
        for leaf_a, leaf_b in pairs:
            if broken and (id(record), leaf_a.overdetermined, leaf_b.overdetermined) in broken:
                continue  # a connect closing a loop: equalityConstraint instead (MLS 9.4.2)
            key_a, key_b = (leaf_a.path, record.a_inside), (leaf_b.path, record.b_inside)
            for key, leaf in ((key_a, leaf_a), (key_b, leaf_b)):
                if key not in members:
                    sets.add(key)
                    members[key] = leaf
                    first_record[key] = record
            sets.union(key_a, key_b)
    for keys in _groups(sets, members):
        keys.sort()
        _set_equations(keys, members, first_record, flow_of, result)
    inside = {key[0] for key in members if key[1]}
    for connector, level in connectors:
        for leaf in connector.leaves():
            if leaf.flow and leaf.path not in inside:
                result.equations.append(_unconnected_flow(leaf, connector, level))
            elif leaf.causality == "input" and leaf.path not in inside and _nested(connector):
                result.unsourced_inputs.append(leaf)
    return result


def _set_equations(keys: list, members: dict, first_record: dict, flow_of, result: ConnectionResult) -> None:
    """The equations (or checks) of one connection set, by the kind of its variables."""
    leaves = [members[k] for k in keys]
    if leaves[0].flow:
        result.equations.append(_flow_sum(keys, members, first_record[keys[0]]))
    elif leaves[0].stream:
        _stream_set(keys, members, first_record[keys[0]], flow_of, result)
    elif leaves[0].variability in ("constant", "parameter"):
        result.asserts += _equal_values(keys, members, first_record)  # known values: checked, not solved
    else:
        sources = [k for k in keys if _is_source(members[k], k[1])]
        root = sources[0] if len(sources) == 1 else keys[0]
        for key in keys:
            if members[key].path != members[root].path:
                result.equations.append(_equality(members[key], members[root], first_record[key]))
        if any(leaf.causality for leaf in leaves):
            _check_sources(keys, members, first_record, result)


def _nested(connector: Instance) -> bool:
    """Whether `connector` belongs to a sub-component (not to the model itself)."""
    return connector.parent not in (None, "")


def _groups(sets: _UnionFind, members: dict) -> list[list]:
    """The connection sets, ordered by their first-seen member."""
    groups: dict = {}
    for key in members:
        groups.setdefault(sets.find(key), []).append(key)
    return list(groups.values())


def paired_leaves(record: ConnectRecord) -> list[tuple[Instance, Instance]]:
    """The scalar variables of the two connectors with the same relative names, in the order of `a`."""
    leaves_a, leaves_b = _leaves_by_name(record)
    return [(leaf, leaves_b[name]) for name, leaf in leaves_a.items() if name in leaves_b]


def _leaves_by_name(record: ConnectRecord) -> tuple[dict, dict]:
    return ({_relative(leaf.path, record.a.path): leaf for leaf in record.a.leaves()},
            {_relative(leaf.path, record.b.path): leaf for leaf in record.b.leaves()})


def _pair_leaves(record: ConnectRecord, errors: list[Diagnostic]) -> list[tuple[Instance, Instance]]:
    """Corresponding scalar variables of the two connectors; EF002 when their structures differ."""
    leaves_a, leaves_b = _leaves_by_name(record)
    mismatch = sorted(set(leaves_a) ^ set(leaves_b))
    if not mismatch:
        mismatch = [n for n in leaves_a if (leaves_a[n].flow, leaves_a[n].stream) != (leaves_b[n].flow,
                                                                                     leaves_b[n].stream)]
    if not mismatch:
        kinds = [n for n in leaves_a if _connect_kind(leaves_a[n]) != _connect_kind(leaves_b[n])
                 and not (leaves_a[n].in_expandable or leaves_b[n].in_expandable)]
        if kinds:
            errors.append(_kind_mismatch(record, leaves_a[kinds[0]], leaves_b[kinds[0]]))
            return []
    if mismatch:
        errors.append(Diagnostic(
            "EF002",
            f"cannot connect `{record.a.path}` ({record.a.cls.full_name}) and `{record.b.path}` "
            f"({record.b.cls.full_name}): their structures differ (`{mismatch[0] or 'value'}`)",
            record.span,
            (Note(f"`{record.a.path}` is declared here", record.a.span),
             Note(f"`{record.b.path}` is declared here", record.b.span)),
        ))
        return []
    return [(leaves_a[name], leaves_b[name]) for name in leaves_a]


def _connect_kind(leaf: Instance) -> tuple[str, str]:
    """What a connected variable must match (MLS §9.3): its type, and causal, constant, parameter or neither."""
    if leaf.variability in ("constant", "parameter"):
        return leaf.cls.name, leaf.variability
    return leaf.cls.name, "causal" if leaf.causality else "acausal"


def _kind_mismatch(record: ConnectRecord, a: Instance, b: Instance) -> Diagnostic:
    def described(leaf: Instance) -> str:
        type_name, kind = _connect_kind(leaf)
        return f"{type_name}, " + {"causal": leaf.causality, "acausal": "neither input nor output"}.get(kind, kind)

    return Diagnostic(
        "EF022", f"`{a.path}` ({described(a)}) cannot be connected to `{b.path}` ({described(b)}): "
        "connected variables must have the same type and both be causal, constant or parameter, or neither "
        "(MLS §9.3)", record.span,
        (Note(f"`{a.path}` is declared here", a.span), Note(f"`{b.path}` is declared here", b.span)))


def _relative(path: str, prefix: str) -> str:
    return path[len(prefix):]


def _origin(kind: OriginKind, record: ConnectRecord) -> Origin:
    return Origin(kind, record.component, record.text)


def _equality(member: Instance, root: Instance, record: ConnectRecord) -> FlatEquation:
    """`member = root`: every other member of a set equals its root (the source, or the first name)."""
    a, b = symbolic.var(member.path), symbolic.var(root.path)
    return FlatEquation(a - b, _origin(OriginKind.CONNECTION, record), record.span, f"{a} = {b}", lhs=a, rhs=b)


def _flow_sum(keys: list, members: dict, record: ConnectRecord) -> FlatEquation:
    """Sum of the set's flows, inside +, outside - (Modelica §9.2); one Add, so O(set size)."""
    terms = [symbolic.var(path) if inside else -symbolic.var(path) for path, inside in keys]
    detail = "flows of " + ", ".join(p for p, _ in keys)
    origin = Origin(OriginKind.FLOW_SUM, record.component, detail)
    text = "".join(("+ " if inside else "- ") + path + " " for path, inside in keys).removeprefix("+ ")
    return FlatEquation(se.Add(*terms), origin, record.span, text + "= 0")


STREAM_EPSILON = 1e-10
"""Regularisation of the mixing weights, in flow units (MLS 15.2 leaves it to the tool): a set whose
flows are all zero mixes its members' values evenly instead of dividing 0 by 0."""


def in_stream_symbol(path: str):
    """The symbol standing for `inStream(path)` (a variable of the flat model, defined by `resolve_connections`)."""
    return symbolic.var(f"inStream({path})")


def _positive_max(x):
    """max(x, 0), smoothed over STREAM_EPSILON: no event when a flow reverses."""
    return (x + se.sqrt(x**2 + STREAM_EPSILON**2)) / 2


def _stream_set(keys: list, members: dict, record: ConnectRecord, flow_of, result: ConnectionResult) -> None:
    """`inStream` of each inside member and the value of each outside member of a stream set (MLS 15.2)."""
    def supply(key):  # (weight, value) a member brings into the set
        path, inside = key
        flow = symbolic.var(flow_of(members[key]).path)
        if inside:
            return _positive_max(-flow), symbolic.var(path)
        return _positive_max(flow), in_stream_symbol(path)

    result.streams = True
    supplies = {key: supply(key) for key in keys}

    def mix(excluded):
        terms = [supplies[k] for k in keys if k != excluded]
        if len(terms) == 1:
            return terms[0][1]
        return se.Add(*[w * v for w, v in terms]) / se.Add(*[w for w, _ in terms])

    for key in keys:
        path, inside = key
        if inside:
            result.in_stream[path] = mix(key)
        else:
            symbol, value = symbolic.var(path), mix(key)
            origin = Origin(OriginKind.CONNECTION, record.component, f"stream {path} of {record.text}")
            result.equations.append(FlatEquation(symbol - value, origin, record.span, f"{symbol} = {value}",
                                                 lhs=symbol, rhs=value))


def _equal_values(keys: list, members: dict, first_record: dict) -> list[FlatAssert]:
    """`assert(member == root)` for each other member of a set of constants or parameters."""
    root = members[keys[0]]
    checks = []
    for key in keys[1:]:
        member = members[key]
        if member.path == root.path:
            continue
        condition = se.Eq(symbolic.var(member.path), symbolic.var(root.path))
        record = first_record[key]
        checks.append(FlatAssert(condition, f"the connected {member.variability}s `{member.path}` and "
                                 f"`{root.path}` differ (MLS §9.2)", record.component, record.span))
    return checks


def _check_sources(keys: list, members: dict, first_record: dict, result: ConnectionResult) -> None:
    """At most one source per causal set; a set without one leaves its inside inputs unsourced."""
    sources = [k for k in keys if _is_source(members[k], k[1])]
    if len(sources) > 1:
        first, second = members[sources[0]], members[sources[1]]
        result.errors.append(Diagnostic(
            "EF003",
            f"`{first.path}` and `{second.path}` both drive the same connection (two outputs in one set)",
            first_record[sources[1]].span,
            (Note(f"`{first.path}` is declared here", first.span),
             Note(f"`{second.path}` is declared here", second.span),
             Note("first connected here", first_record[sources[0]].span)),
        ))
    if not sources:
        result.unsourced_inputs += [members[k] for k in keys if members[k].causality == "input" and k[1]]


def _is_source(leaf: Instance, inside: bool) -> bool:
    """An inside output or an outside input feeds a connection set."""
    return (leaf.causality == "output") == inside and leaf.causality in ("input", "output")


def _unconnected_flow(leaf: Instance, connector: Instance, level: str) -> FlatEquation:
    origin = Origin(OriginKind.UNCONNECTED_FLOW, level, f"{connector.path} is not connected")
    symbol = symbolic.var(leaf.path)
    return FlatEquation(symbol, origin, leaf.span, f"{symbol} = 0", lhs=symbol, rhs=se.Integer(0))
