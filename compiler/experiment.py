"""Simulation settings: the experiment annotation and the overrides of `simulate`, checked before a run.

`StopTime = -1`, `Interval = 0` or a grid of 10^15 output points are mistakes a user wants to hear
about from `mph check`, located at the annotation, and from `mph simulate` before anything is
integrated or allocated: `settings_problems` is the one list of rules for both.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..lang import limits
from ..lang.limits import element_count_text

if TYPE_CHECKING:  # for annotations only: a cached model's run checks settings without the AST (50 ms)
    from ..lang import ast
    from ..lang.source import Span

KNOWN = ("StartTime", "StopTime", "Tolerance", "Interval")
"""The experiment settings `mph simulate` reads (others are parsed and ignored, as Modelica tools do)."""


def real_value(value) -> float | None:
    """`value` as a finite float, or None (a string, a complex `sqrt(-1)`, `log(0)`, an array)."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        number = float(value)
        return number if math.isfinite(number) else None
    from . import symengine_api as api  # here: a cached run checks its settings without symengine

    if api.is_real_constant(value):
        number = api.real_constant(value)
    else:
        return None
    return number if math.isfinite(number) else None


def output_points(start: float, stop: float, interval: float | None, points: int | None) -> int:
    """How many output times the grid from `start` to `stop` has (as `runtime.simulate.output_grid`)."""
    if interval is not None:
        steps = min((stop - start) / interval, 1e300)
        return int(steps) + (1 if float(steps).is_integer() else 2)
    return max(int(points or 500), 2)


def settings_problems(start: float, stop: float, interval: float | None = None, points: int | None = None,
                      tolerance: float | None = None) -> list[tuple[str, str]]:
    """(setting, message) for each rule the settings break; [] when they can be simulated."""
    problems = []
    if not (math.isfinite(start) and math.isfinite(stop)):
        return [("StopTime", f"the start and stop times must be finite numbers, not {start:g} and {stop:g}")]
    if not stop > start:
        problems.append(("StopTime", f"the stop time {stop:g} must be after the start time {start:g}"))
    if interval is not None and not interval > 0:
        problems.append(("Interval", f"the output interval must be positive, not {interval:g}"))
    if points is not None and points < 2:
        problems.append(("Interval", f"at least 2 output points are needed, not {points}"))
    if tolerance is not None and not 0 < tolerance < 1:
        problems.append(("Tolerance", f"the tolerance must be between 0 and 1, not {tolerance:g}"))
    if not problems:
        count, most = output_points(start, stop, interval, points), limits.current().output_points
        if count > most:
            problems.append(("Interval", f"the output grid would have {element_count_text(count)} points "
                             f"(from {start:g} to {stop:g} every {interval:g}); at most "
                             f"{element_count_text(most)} are kept: choose a larger interval"
                             if interval is not None else
                             f"{element_count_text(count)} output points asked; at most {element_count_text(most)}"))
    return problems


def settings_in(annotation: ast.Annotation | None):
    """(name, value expression, span) of each `experiment(Name = value)` setting of a class annotation."""
    for argument in annotation.arguments if annotation is not None else ():
        if argument.name != ("experiment",) or argument.modification is None:
            continue
        for item in argument.modification.arguments:
            if item.modification is not None and item.modification.binding is not None:
                yield ".".join(item.name), item.modification.binding, item.span


def checked_setting(name: str, value, expr: ast.Expr, span: Span | None) -> float:
    """The float of setting `name` = `expr` (evaluated: `value`); EF011 when it is no finite real number."""
    from ..lang.printer import print_expr
    from .instantiate import StructuralError

    number = real_value(value)
    if number is None:
        raise StructuralError("EF011", f"the experiment setting `{name} = {print_expr(expr)}` is not a finite "
                              "number", span)
    return number


def annotation_problems(settings: dict[str, float]) -> list[tuple[str, str]]:
    """`settings_problems` of an experiment annotation, with the defaults `simulate` uses for the rest."""
    return settings_problems(settings.get("StartTime", 0.0), settings.get("StopTime", 1.0),
                             settings.get("Interval"), None, settings.get("Tolerance"))


def result_bytes_problem(system, start: float, stop: float, interval, points) -> list[str]:
    """[message] when the results of `system` on this grid would not fit the result-size limit, else []."""
    rows = 2 * system.n + len(system.p) + len(system.output_names)
    count = output_points(start, stop, interval, points)
    size = 8 * rows * count
    most = limits.current().result_bytes
    if size <= most:
        return []
    return [f"the results would take {size / 2**30:,.1f} GiB ({element_count_text(count)} output points of "
            f"{element_count_text(rows)} values); at most {most / 2**30:,.1f} GiB: choose a larger interval "
            "or fewer points (MPH_MAX_RESULT_BYTES raises the limit)"]
