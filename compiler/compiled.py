"""`CompiledModel`, the code generator's output, and `load_source`, which executes it.

Kept apart from `codegen` so that a model found in the cache loads without
importing the compiler (symengine, sympy, the parser): this module imports
nothing of them.
"""

from __future__ import annotations

import hashlib
import linecache
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: importing them would load symengine
    from .solveir import SolveIR
    from .structure.structured import StructuredDAE


@dataclass
class CompiledModel:
    """A generated model: its source, the DAESystem built from it, and what it came from."""

    source: str
    """The generated Python module."""
    system: object
    """`runtime.system.DAESystem`."""
    structured: StructuredDAE | None = None
    """The structure stage's system (reports, state selection)."""
    timings: dict[str, float] = field(default_factory=dict)
    generated: StructuredDAE | None = None
    """The system the code computes: `structured` without its closed-form algebraics."""
    ir: SolveIR | None = None
    """What was printed."""


def load_source(source: str, model_name: str) -> dict:
    """Execute generated source (ours, never model text) under a linecache-registered filename."""
    digest = hashlib.sha1(source.encode()).hexdigest()[:12]
    filename = f"<mphlang:{model_name}:{digest}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    namespace: dict = {"__name__": f"mphlang_generated_{digest}"}
    exec(compile(source, filename, "exec"), namespace)  # noqa: S102 - generated from the checked AST only
    return namespace
