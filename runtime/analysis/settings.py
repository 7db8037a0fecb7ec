"""The settings every run of a study shares, in a module of their own: a single simulation needs
them too, without the process pools and criteria of `runs` (whose imports cost a cached model's
start-up time)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class RunSettings:
    """The arguments of `runtime.simulate.simulate` shared by every run of a study."""

    t0: float
    t1: float
    solver: str = "bdf"
    rtol: float = 1e-6
    atol: float = 1e-8
    interval: float | None = None
    points: int | None = None
    params: dict = field(default_factory=dict)
    """Parameter values of every run (a run's own values override them)."""
    inputs: dict = field(default_factory=dict)
    """Top-level inputs: a constant, a (times, values) table or a function of t."""
