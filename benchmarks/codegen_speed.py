"""Seconds per stage of code generation (`compiler.codegen.generate`) on the mass chain.

    python benchmarks/codegen_speed.py [N ...]      (default: 100 1000)

The structure stage runs once per N (untimed); `generate` then runs `REPEATS`
times and every stage reports its best CPU time (`time.process_time`: the least
disturbed by other load on the machine), as does the total (also in wall seconds). Stages are the module-level steps
`generate` calls, timed by wrapping them in `codegen`'s namespace; a step
called inside another (`_function` under `_init_functions`) counts for the
outer one only, so the stages add up to about the total.
"""

from __future__ import annotations

import functools
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import write_model_for_n  # noqa: E402

REPEATS = 3

STAGES = ("solver_system", "relation_descriptions", "plan_events", "_function", "_jacobian_function",
          "_outputs", "_init_functions", "_simplified_functions", "_start_function",
          "_refine_function", "_param_update_function", "event_source", "_metadata", "load_source")
"""Names in `compiler.codegen` that `generate` calls; `_function` is reported per generated function."""


class StageTimer:
    """Wraps the stage functions of `codegen` and adds up their outermost calls' seconds."""

    def __init__(self, codegen) -> None:
        self.seconds: dict[str, float] = {}
        self._depth = 0
        self._codegen = codegen
        self._originals = {name: getattr(codegen, name) for name in STAGES}

    def __enter__(self) -> StageTimer:
        for name, fn in self._originals.items():
            setattr(self._codegen, name, self._wrapped(name, fn))
        return self

    def __exit__(self, *exc) -> None:
        for name, fn in self._originals.items():
            setattr(self._codegen, name, fn)

    def _wrapped(self, name: str, fn):
        @functools.wraps(fn)
        def timed(*args, **kwargs):
            self._depth += 1
            started = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self._depth -= 1
                if self._depth == 0:
                    label = name if name != "_function" else f"_function({args[0]})"
                    self.seconds[label] = self.seconds.get(label, 0.0) + time.process_time() - started
        return timed


def stage_seconds(structured) -> tuple[dict[str, float], float, float]:
    """(best CPU seconds per stage, best total CPU seconds, best total wall seconds) of `REPEATS`
    runs of `generate(structured)`."""
    from mphlang.compiler import codegen

    best: dict[str, float] = {}
    best_total = best_wall = float("inf")
    for _ in range(REPEATS):
        with StageTimer(codegen) as timer:
            started, started_wall = time.process_time(), time.perf_counter()
            codegen.generate(structured)
            total, wall = time.process_time() - started, time.perf_counter() - started_wall
        best_total, best_wall = min(best_total, total), min(best_wall, wall)
        for label, seconds in timer.seconds.items():
            best[label] = min(best.get(label, float("inf")), seconds)
    return best, best_total, best_wall


def report(n: int, stages: dict[str, float], total: float, wall: float) -> None:
    print(f"N = {n}: generate {total:.3f} s CPU, {wall:.3f} s wall (best of {REPEATS}); CPU seconds per stage:")
    for label, seconds in sorted(stages.items(), key=lambda item: -item[1]):
        print(f"  {label:<32} {seconds:8.3f} s")
    print(f"  {'(not in a stage)':<32} {max(0.0, total - sum(stages.values())):8.3f} s")


def main(argv: list[str]) -> None:
    import mphlang

    sizes = [int(a) for a in argv] or [100, 1000]
    with tempfile.TemporaryDirectory() as folder:
        os.environ.setdefault("MPH_CACHE_DIR", folder)
        for n in sizes:
            model = mphlang.load(write_model_for_n("MassChain", n, Path(folder)))
            report(n, *stage_seconds(model.structured))


if __name__ == "__main__":
    main(sys.argv[1:])
