"""Generated code for events: indicators, time events, `when` conditions and actions, asserts.

Inside event code the vector `pp` holds the discrete variables' values from
before the event iteration step, so `pre(d)` of a discrete `d` is `pp[k]`;
`pre(x)` of a continuous `x` is its left limit, which is the current
`y` value when the actions run (reinit values are computed from the state
before any of them is applied: all actions of a branch are simultaneous).

`initial()` is the keyword argument `initial` of `when_conditions` and of the
actions: the runtime passes True at the initial event, right after the
consistent initialization, so `when initial() then ... end when` acts there
(Modelica §8.6); everywhere else in event code it is False.
"""

from __future__ import annotations

import symengine as se

from . import symbolic
from .funcgen import message_code
from . import symengine_api as api
from .pycode import Printer

_UNPACK = "    y = y.tolist(); yp = yp.tolist(); p = p.tolist(); u = u.tolist(); pp = pp.tolist()"


class EventPrinter(Printer):
    """Printer for event code: `pre(d)` of discrete variables and the event built-ins.

    `left`, when given, prints the `pre(...)` inside `edge` and `change`: in
    `when` conditions those read the values at the last accepted point
    before the event (`py`, `pyp`), so `edge(x > 0.5)` of a continuous x is
    true at the event where the relation became true.
    """

    def __init__(self, names, left: Printer | None = None, initial: str = "False", calls: dict | None = None):
        super().__init__(names, calls)
        self.left = left
        self.initial = initial  # the code of initial(): a variable of the function, or False

    def _call(self, expr) -> str:
        name = expr.get_name()
        args = [self.print(a) for a in expr.args]
        if name == "sample":
            return f"_sample(t, {args[0]}, {args[1]})"
        if name == "initial":
            return self.initial
        if name == "terminal":
            return "False"
        before = self.left or self
        if name == "edge":
            return f"(bool({args[0]}) and not bool({before.print(_pre_of(expr.args[0]))}))"
        if name == "change":
            return f"({args[0]} != {before.print(_pre_of(expr.args[0]))})"
        return super()._call(expr)


def _pre_of(expr):
    if api.is_symbol(expr):
        return symbolic.pre(expr)
    return expr.xreplace({s: symbolic.pre(s) for s in expr.free_symbols if not symbolic.is_pre(s)})


def event_source(ir, names, function_source, calls: dict | None = None) -> str:
    """The event part of the generated module for a `solveir.SolveIR` (see module docstring);
    `calls` the generated names of kept functions and delays (`funcgen.function_source`)."""
    first = len(ir.parameters)
    discrete = {d.name: first + k for k, d in enumerate(ir.discrete)}

    def event_names(name: str) -> str:
        if name.startswith("pre(") and name[4:-1] in discrete:
            return f"pp[{discrete[name[4:-1]]}]"
        return names(name)

    def left_names(name: str) -> str:
        code = event_names(name)
        if name.startswith("pre(") and code.startswith(("y[", "yp[")):
            return "p" + code  # y[i] -> py[i], yp[i] -> pyp[i]
        return code

    printer = EventPrinter(event_names, calls=calls)
    conditions_printer = EventPrinter(event_names, left=EventPrinter(left_names, initial="initial", calls=calls),
                                      initial="initial", calls=calls)
    actions_printer = EventPrinter(event_names, initial="initial", calls=calls)
    asserts = [a.condition if a.kind == "sign" else se.Piecewise((1.0, a.condition), (-1.0, True))
               for a in ir.asserts]
    parts = [
        function_source("indicators", [i.expression for i in ir.indicators], printer),
        "INDICATOR_INFO = " + repr([[i.description, i.location] for i in ir.indicators]),
        _time_event_function(ir.time_events, printer),
        _conditions_function(ir.whens, conditions_printer),
        _actions(ir.whens, names, actions_printer),
        function_source("assert_values", asserts, printer),
        f"ASSERT_INFO = {[[a.message, a.location, a.kind] for a in ir.asserts]!r}",
        _assert_texts(ir.asserts, printer),
    ]
    return "\n\n\n".join(parts)


def _time_event_function(time_events, printer) -> str:
    """`next_time_event(t, p, labelled=False)`: the first scheduled instant after t (and its label)."""
    lines = ["def next_time_event(t, p, labelled=False):", "    p = p.tolist(); y = yp = u = pp = None",
             "    best, label = inf, ''", "    margin = 1e-12 * max(1.0, abs(t))"]
    for event in time_events:
        text = f"time event {event.description}" + (f" at {event.location}" if event.location else "")
        instant = printer.print(event.instant)
        where = f" ({event.location})" if event.location else ""
        if event.interval is None:
            lines.append(f"    at = {instant}")
        else:
            interval = printer.print(event.interval)
            lines += [f"    start, step = {instant}, {interval}",
                      "    if not margin < step < inf:  # a parameter set to 0 or less, below the time resolution, or inf",
                      f"        raise ValueError('error[ER014]: the interval of ' + {event.description!r} + ' is ' "
                      f"+ format(step, 'g') + '; it must be finite and above the time resolution ' "
                      f"+ format(margin, 'g') + {where!r})",
                      "    at = start if t < start - margin else start + (math.floor((t - start) / step + 1e-9) + 1) * step"]
        lines.append(f"    if t + margin < at < best:\n        best, label = at, {text!r}")
    lines.append("    return (best, label) if labelled else best")
    return "\n".join(lines)


def _conditions_function(branches, printer) -> str:
    items = ", ".join(f"bool({printer.print(b.condition)})" for b in branches)
    info = [{"clause": b.clause, "location": b.location} for b in branches]
    return "\n".join(["def when_conditions(t, y, yp, p, u, pp, py=None, pyp=None, initial=False):",
                      "    py, pyp = (y, yp) if py is None else (py, pyp)", _UNPACK,
                      "    py = list(py); pyp = list(pyp)", f"    return [{items}]", "",
                      "", f"WHEN_INFO = {info!r}"])


def _actions(branches, names, printer) -> str:
    """`_when_k(t, y, yp, p, u, pp, initial)` per branch: its assignments in dependency order, then its
    reinits (all computed from the state before any of them), then its terminate() message."""
    blocks, functions = [], []
    for k, branch in enumerate(branches):
        lines = [f"def _when_{k}(t, y, yp, p, u, pp, initial=False):", _UNPACK]
        reinits, message = [], "None"
        for j, action in _ordered(branch.actions):
            if action.kind == "terminate":
                message = message_code(action.message, action.text, printer)
                continue
            target = names(action.target)
            if action.kind == "reinit":  # all reinits see the states before any of them
                lines.append(f"    _v{j} = {printer.print(action.value)}")
                reinits.append(f"    {target} = _v{j}")
            else:  # a discrete assignment is seen by the equations of the branch after it
                lines.append(f"    {target} = {printer.print(action.value)}")
        lines += reinits + [f"    return np.array(y, dtype=float), np.array(p, dtype=float), {message}"]
        blocks.append("\n".join(lines))
        functions.append(f"_when_{k}")
    blocks.append(f"WHEN_ACTIONS = [{', '.join(functions)}]")
    return "\n\n\n".join(blocks)


def _ordered(actions) -> list:
    """(index, action) with every discrete assignment after those whose targets it reads.

    The equations of a `when` branch hold together (Modelica §8.3.5), so
    `I = pre(I) + e; u = k*I;` gives u from the new I, whatever their order in
    the text. Kahn's algorithm, ties in declaration order; the reinits and
    terminate() keep their places after the assignments.
    """
    assigns = [(j, a) for j, a in enumerate(actions) if a.kind == "assign"]
    targets = {a.target: j for j, a in assigns}
    needs = {j: {targets[s.name] for s in a.value.free_symbols if s.name in targets} - {j}
             for j, a in assigns}
    order, placed = [], set()
    while len(order) < len(assigns):
        ready = [(j, a) for j, a in assigns if j not in placed and needs[j] <= placed]
        if not ready:  # a cycle among the assignments: keep the rest in declaration order
            ready = [(j, a) for j, a in assigns if j not in placed]
        order.append(ready[0])
        placed.add(ready[0][0])
    return order + [(j, a) for j, a in enumerate(actions) if a.kind != "assign"]


def _assert_texts(asserts, printer) -> str:
    """`ASSERT_TEXTS`: per assert, None or (t, y, yp, p, u) -> its message with `String(x)` formatted there."""
    blocks, names = [], []
    for k, item in enumerate(asserts):
        if not item.text:
            names.append("None")
            continue
        blocks.append("\n".join([f"def _assert_text_{k}(t, y, yp, p, u):", _UNPACK.replace("; pp = pp.tolist()", ""),
                                 f"    return {message_code(item.message, item.text, printer)}"]))
        names.append(f"_assert_text_{k}")
    return "\n\n\n".join(blocks + [f"ASSERT_TEXTS = [{', '.join(names)}]"])
