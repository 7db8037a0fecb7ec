"""Limits on what one model may ask of the compiler, so that any file is answered in bounded time and memory.

A model file is data from anywhere: a typo (`Real a[1000000000]`), a generated model or a hostile
file must get a located message, not exhaust the machine or Python's stack. Each limit bounds one
resource and is checked where the resource is spent, with the declaration in the message:

| limit             | bounds                                                                 | checked in |
|-------------------|------------------------------------------------------------------------|------------|
| `elements`        | scalar elements of one array, one range or `for`, and of the whole model | compiler: instantiate, symbolic |
| `nesting`         | parser stack entries: parentheses, calls, arrays, blocks inside each other | lang: engine |
| `instance_depth`  | components inside components (`a.b.c...`)                              | compiler: instantiate |
| `extends_depth`   | `extends` chains (a base of a base of ...)                             | compiler: instantiate |
| `expression_depth`| nesting of a symbolic expression built while flattening (inlined functions) | compiler: functions |
| `expression_size` | nodes of such an expression as a tree (repeated subtrees counted each time) | compiler: functions |
| `output_points`   | times on a simulation's output grid                                    | compiler: experiment |
| `result_bytes`    | memory of one simulation's recorded results                            | mphlang: session |

The depth limits are what lets the compiler's recursive walks stay recursive: recursion is then
bounded by these numbers, never by the file. Long flat chains (a 10,000-term sum) are no
nesting: the parser reduces them as it goes and the converter walks them with a loop.

Values come from `MPH_MAX_<NAME>` environment variables (`MPH_MAX_ELEMENTS=100000`), else the
defaults below; `configure(elements=...)` or `mph ... --max-elements N` sets them for the process.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, fields, replace


@dataclass(frozen=True)
class Limits:
    """The limits in force (see the module docstring)."""

    elements: int = 1_000_000
    """Scalar elements of one array or range, and components and variables of one model. A scalar
    variable with its equation takes about 2 KB through flattening (measured: 300 MB for 100,000),
    so the default keeps a check of the largest model allowed near 2 GB."""
    nesting: int = 200
    """Parser stack entries (each parenthesis, call, array brace or block adds about one)."""
    instance_depth: int = 64
    """Levels of components inside components."""
    extends_depth: int = 64
    """Classes in one chain of `extends`."""
    expression_depth: int = 150
    """Nesting of one inlined function call's value (nested calls build deep ones); the generated
    Python allows 200 nested parentheses, about one per level."""
    expression_size: int = 200_000
    """Nodes of one inlined function call's value as a tree (shared subtrees counted each time)."""
    output_points: int = 10_000_000
    """Times on a simulation's output grid (the experiment's or the command line's)."""
    result_bytes: int = 4 << 30
    """Memory the recorded results of one simulation may take (y, y', parameters and outputs)."""


def _from_environment() -> Limits:
    values = {}
    for item in fields(Limits):
        text = os.environ.get(f"MPH_MAX_{item.name.upper()}")
        if text is None:
            continue
        try:
            values[item.name] = max(1, int(float(text)))
        except ValueError:
            continue  # a malformed setting keeps the default rather than breaking every command
    return Limits(**values)


_CURRENT = _from_environment()


def current() -> Limits:
    """The limits in force."""
    return _CURRENT


def configure(**changes: int) -> Limits:
    """Set some limits for this process (`configure(elements=10**5)`); returns the previous ones."""
    global _CURRENT
    previous = _CURRENT
    _CURRENT = replace(_CURRENT, **{name: max(1, int(value)) for name, value in changes.items()})
    return previous


def restore(previous: Limits) -> None:
    """Put back limits returned by `configure`."""
    global _CURRENT
    _CURRENT = previous


def element_count_text(count: int) -> str:
    """A count for messages: `1,000,000,000`."""
    return f"{count:,}"
