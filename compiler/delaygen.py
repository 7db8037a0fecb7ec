"""Generated code of `delay(e, d[, dmax])`: the history buffer, the values it records, the step limit.

In the equations the k-th delay is the application `delay(k, d, time)` (`flat.FlatDelay`);
it is printed as `DELAYS.value(k, t, d, e_k)`, which interpolates the recorded
history of e_k at t - d (`runtime/delay.py`) and takes e_k's current value
before anything is recorded (MLS 3.7.4.1: e(t0) for time <= t0 + d).
`delay_values` gives the current values of every e_k for the runtime to
record; `delay_limit(p)` the smallest constant delay (the longest step that
keeps every query in the recorded past) and the largest dmax (how much
history to keep).
"""

from __future__ import annotations

from . import symbolic
from .pycode import Printer

IMPORT = '''\
try:
    from mphlang.runtime.delay import DelayBuffer as _DelayBuffer
except ImportError:  # a standalone copy written by `mph compile`
    from mphlang_runtime.delay import DelayBuffer as _DelayBuffer
'''

NONE = "DELAYS = None\ndelay_values = None\ndelay_limit = None"


class DelayCall:
    """Prints `delay(k, d, time)` for the expression printer (`pycode.Printer.calls`)."""

    def __init__(self, expressions: list) -> None:
        self.expressions = expressions

    def __call__(self, printer: Printer, application) -> str:
        k, delay, _ = application.args
        current = printer.print(self.expressions[int(k)])
        return f"DELAYS.value({int(k)}, t, {printer.print(delay)}, {current})"


def delay_calls(ir) -> dict:
    """{"delay": DelayCall} for the printers of a `solveir.SolveIR`, or {} for a model without delays."""
    if not ir.delays:
        return {}
    return {"delay": DelayCall([d.expression for d in ir.delays])}


def delay_source(ir, names, function_source, printer: Printer) -> str:
    """`DELAYS`, `delay_values(t, y, yp, p, u)` and `delay_limit(p)` of the generated module."""
    if not ir.delays:
        return NONE
    call = printer.calls["delay"]
    known = {symbolic.var(q.name) for q in ir.parameters}
    constant = [d.delay for d in ir.delays if d.delay.free_symbols <= known]
    limit = Printer(lambda name: names(name).replace("p[", "q["))
    smallest = f"min([{', '.join(limit.print(d) for d in constant)}], default=inf)"
    largest = f"max([{', '.join(limit.print(d.max_delay) for d in ir.delays)}], default=0.0)"
    return "\n\n\n".join([
        IMPORT + f"DELAYS = _DelayBuffer({len(ir.delays)})",
        function_source("delay_values", call.expressions, printer),
        "\n".join(["def delay_limit(p):", "    q = list(p)", f"    return {smallest}, {largest}"]),
    ])
