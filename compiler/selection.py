"""Which class to simulate: the one `-m NAME` names, else the default model of the compiled files.

`-m` takes a full name (`Lib.Examples.Test`, looked up from the top and the
library roots) or the name of a class of the files (`Test` for a file
`within Lib.Examples; model Test ...`). Without `-m` the default is the only
non-partial `model` of the files (nested in their packages too); when there is
no model, the only non-partial `block` or `class`. When a tier has several
candidates, those that another candidate uses by name (as a component type or a
base class, read from the syntax alone) are left out: a file holding a block and
the test bench that uses it simulates the bench. Otherwise EF001 lists them.
"""

from __future__ import annotations

from ..lang import ast
from ..lang.diagnostics import CompileError, Diagnostic, Note
from .lookup import ClassRef, ClassWorld, extends_cycle

DEFAULT_TIERS = (("model",), ("block", "class"))
"""Restrictions that can be the default model, in order of preference."""
NOT_SIMULATED = ("package", "function", "type")
"""Restrictions of classes that `-m` cannot name: they have no instance to simulate."""


def choose_model(modules: list[ast.Module], world: ClassWorld, model_name: str | None) -> ClassRef:
    """The class to flatten: `model_name`, else the default model of the files (EF001 if none or unclear)."""
    chosen = named_class(world, model_name) if model_name else _default(modules, world)
    world.require_supported(chosen)
    if chosen.restriction in NOT_SIMULATED:
        span = chosen.cdef.span if chosen.cdef is not None else None
        raise CompileError([Diagnostic("EF001", f"`{chosen.full_name}` is a {chosen.restriction}, which cannot be "
                                       "simulated", span, (Note("name a model, block or class with -m"),))])
    return chosen


def _default(modules: list[ast.Module], world: ClassWorld) -> ClassRef:
    """The only non-partial model of the files, else the only block or class (see the module docstring)."""
    candidates: list[ClassRef] = []
    for restrictions in DEFAULT_TIERS:
        candidates = []
        for cls in world.module_classes:
            _collect(cls, world, restrictions, candidates)
        if len(candidates) > 1:
            candidates = _unused(candidates)
        if len(candidates) == 1:
            return candidates[0]
        if candidates:
            break
    cycle = next((d for d in (extends_cycle(c, world) for c in candidates or world.module_classes)
                  if d is not None), None)
    if cycle is not None:  # a broken class makes the choice moot: report it whichever model was meant
        raise CompileError([cycle])
    raise _no_default(modules, world, candidates)


def named_class(world: ClassWorld, model_name: str) -> ClassRef:
    """The class `-m` names: a full name, else a class of the compiled files by its own name, or a
    class inside one of them (`Examples.Test` in the library folder `Lib`)."""
    parts = tuple(model_name.split("."))
    found = world.resolve_class(parts, None, quiet=True)
    if found is not None:
        return found
    for cls in world.module_classes:
        found = _member_path(world, cls, parts[1:] if cls.name == parts[0] else parts)
        if found is not None:
            return found
    return world.resolve_class(parts, None)  # raises EN001 with suggestions


def _member_path(world: ClassWorld, cls: ClassRef, parts: tuple[str, ...]) -> ClassRef | None:
    """The class reached from `cls` through the members `parts`, None if one is missing."""
    for part in parts:
        member = world.member(cls, part)
        if member is None or member.cls is None:
            return None
        cls = member.cls
    return cls


def _collect(cls: ClassRef, world: ClassWorld, restrictions: tuple[str, ...], out: list[ClassRef]) -> None:
    """Non-partial classes of `restrictions` in `cls` and the packages written inside it (not its folder)."""
    if cls.cdef is None:
        return
    if cls.cdef.restriction in restrictions and not cls.cdef.partial:
        out.append(cls)
    elif cls.cdef.restriction == "package":
        for element in cls.elements():
            if isinstance(element, ast.ClassDef):
                _collect(world.nested(cls, element), world, restrictions, out)


def _unused(candidates: list[ClassRef]) -> list[ClassRef]:
    """The candidates no other candidate names as a component type or base class."""
    used: set[str] = set()
    for cls in candidates:
        for element in cls.elements():
            if isinstance(element, ast.Component):
                used.add(element.type_name.parts[-1].name)
            elif isinstance(element, ast.Extends):
                used.add(element.base.parts[-1].name)
    return [c for c in candidates if c.name not in used]


def _no_default(modules: list[ast.Module], world: ClassWorld, candidates: list[ClassRef]) -> CompileError:
    names = ", ".join(f"`{c.full_name}`" for c in candidates)
    folders = [c for c in world.module_classes if c.folder is not None]
    if candidates:
        what, notes = f"several candidates: {names}", (Note("pick one with -m NAME"),)
    elif folders:
        what = f"`{folders[0].full_name}` is a library folder"
        notes = (Note(f"name the model with -m, e.g. -m {folders[0].full_name}.NAME"),)
    else:
        what, notes = "no non-partial model, block or class in the file", ()
    span = modules[0].span if modules else None
    return CompileError([Diagnostic("EF001", f"cannot choose the model to flatten: {what}", span, notes)])
