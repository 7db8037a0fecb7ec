"""Structural parameters: a new value recompiles the model (through the cache), never goes unheard.

A parameter used while flattening (`Real x[N]`, `for i in 1:N`, `if useDamper then ...`) fixed
the model's equations: passing `N = 2000` to the compiled system would change a number nothing
reads. `simulate(params={"N": 2000})` (and `mph simulate -p N=2000`) therefore flattens the model
again as `Model(N = 2000)`; the generated code is cached under a key that includes the new
values, so the second run with the same values compiles nothing.
"""

from __future__ import annotations


def structure_variant(model, params: dict | None):
    """(model to run, params left for it): `model` itself when no structural parameter changes."""
    if not params:
        return model, params
    structural = set(model.structural_parameters())
    defaults = dict(zip(model.system.param_names, model.system.p))
    changed = {name: float(value) for name, value in params.items()
               if name in structural and float(value) != float(defaults.get(name, float("nan")))}
    if not changed:
        return model, params
    _refuse_unreachable(changed)
    modifiers = {**model.modifiers, **changed}
    key = tuple(sorted(modifiers.items()))
    if key not in model._variants:
        from .session import Model

        model._variants[key] = Model(model.path, model.model_name, model.libs, modifiers=modifiers)
    rest = {name: value for name, value in params.items() if name not in changed}
    return model._variants[key], rest


def _refuse_unreachable(changed: dict) -> None:
    """A structural parameter inside an array element (`m[2].n`) has no modifier syntax: refused."""
    from .session import ModelUsageError

    for name in changed:
        if "[" in name:
            raise ModelUsageError(f"`{name}` is a structural parameter (it sets sizes or equations) inside an "
                                  "array element: it cannot be changed at run time; change it in the model")
