"""Numeric values of parameters and start values at the defaults.

Parameters may depend on other parameters (`parameter Real w = 2*pi*f`);
they are evaluated in dependency order. Codegen keeps every parameter in
the p vector and recomputes the dependent ones from the free ones, so a
`-p f=50` override reaches `w` too.
"""

from __future__ import annotations

import math

import graphlib

import symengine as se

from ..lang.diagnostics import Note, error
from . import symbolic
from . import symengine_api as api
from .flat import FlatModel, FlatVariable


def dependency_order(params: list[FlatVariable]) -> list[FlatVariable]:
    """Parameters sorted so each binding only uses earlier ones; a cycle is an error."""
    by_symbol = {symbolic.var(p.name): p for p in params}
    sorter = graphlib.TopologicalSorter()
    for p in params:
        deps = [by_symbol[s].name for s in _symbols(p.binding) if s in by_symbol]
        sorter.add(p.name, *deps)
    try:
        order = list(sorter.static_order())
    except graphlib.CycleError as exc:
        cycle = exc.args[1]
        first = next(p for p in params if p.name == cycle[0])
        raise error("EF090", "parameters depend on each other in a cycle: " + " -> ".join(cycle),
                    first.span, Note("break the cycle by giving one of them a value")) from None
    named = {p.name: p for p in params}
    return [named[name] for name in order]


def _symbols(expr) -> set:
    return set(expr.free_symbols) if isinstance(expr, se.Basic) else set()


def parameter_values(flat: FlatModel) -> dict[se.Symbol, float]:
    """Every parameter and constant at its default, by symbol (NaN for a parameter without value).

    A binding whose value is no real number at the defaults (`sqrt(q)` with q = -1) is an
    EI005 error at the parameter; so is a start, nominal, min or max value of a variable.
    """
    values: dict[se.Symbol, float] = {}
    for p in dependency_order(numeric_parameters(flat)):
        values[symbolic.var(p.name)] = _located(p, "value", p.binding, values, float("nan"))
    for variable in flat.variables.values():
        for attribute in ("start", "nominal", "min", "max"):
            _located(variable, attribute, getattr(variable, attribute), values, 0.0)
    return values


def _located(variable: FlatVariable, what: str, expr, values: dict, default: float) -> float:
    try:
        return evaluate(expr, values, default, strict=True)
    except NotReal as exc:
        raise error("EI005", f"the {what} of `{variable.name}` is not a real number at the parameters' "
                    f"defaults: {exc}", variable.span) from None


def numeric_parameters(flat: FlatModel) -> list[FlatVariable]:
    """Parameters and constants with a numeric value: every one but the `String`s, which are
    known while flattening and substituted there (they have no place in the p vector)."""
    return [p for p in flat.parameters() if p.type_name != "String"]


class NotReal(ValueError):
    """A value that is no real number: `sqrt(-1)`, `log(0)`, `asin(2)` (the text says which)."""


def evaluate(expr, values: dict, default: float = 0.0, strict: bool = False) -> float:
    """`expr` as a float with `values` substituted; `default` for None and for what still has symbols.

    A value that is no real number is NaN, or NotReal when `strict`.
    """
    if expr is None or isinstance(expr, str):
        return default
    if isinstance(expr, (int, float, bool)):
        return float(expr)
    mapping = {s: values[s] for s in expr.free_symbols if s in values} if expr.free_symbols else {}
    if mapping and not _floors_finite(expr, mapping):
        if strict:
            raise NotReal(f"`{symbolic.to_modelica(expr)}` takes floor or ceil of an infinite value")
        return float("nan")
    substituted = expr.xreplace(mapping) if mapping else expr
    try:
        return float(substituted)
    except (RuntimeError, TypeError, ValueError):
        pass
    if substituted.free_symbols or api.any_call(substituted, _is_kept_call):
        return default  # free symbols left, or a kept function's value (computed by generated code)
    if api.is_real_constant(substituted):
        return api.real_constant(substituted)
    if strict:
        raise NotReal(f"`{symbolic.to_modelica(expr)}` is `{substituted}`")
    return float("nan")


def _floors_finite(expr, mapping: dict) -> bool:
    """Whether every floor/ceil in `expr` has a finite argument once `mapping` is substituted:
    symengine evaluating floor of an infinite Float raises SIGFPE, which ends the process."""
    floors: list = []

    def collect(node) -> bool:
        if api.kind(node) in ("floor", "ceil"):
            floors.append(node)
        return False  # visit every call

    api.any_call(expr, collect)
    for node in reversed(floors):  # inner ones first: evaluating an outer one evaluates them
        try:
            value = float(node.args[0].xreplace(mapping))
        except (RuntimeError, TypeError, ValueError):
            continue
        if not math.isfinite(value):
            return False
    return True


def _is_kept_call(node) -> bool:
    """Whether `node` applies a function kept as code (its value exists only at run time)."""
    name = api.call_name(node)
    return name is not None and symbolic.kept_call_parts(name) is not None
