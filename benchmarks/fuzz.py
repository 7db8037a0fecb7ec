"""Fuzz the compiler with N seeded mutants (tests/robust/fuzzing.py) and print the outcome counts.

    python benchmarks/fuzz.py --n 100000                 # all of them, in worker processes
    python benchmarks/fuzz.py --start 20000 --n 5000     # one slice (the counts of slices add up)
    python benchmarks/fuzz.py --case 1234 --show         # one mutant: its text and its answer

Each case runs in a worker process under the fuzzer's budget (10 s of CPU, 2 GB more address
space, element limit `fuzzing.ELEMENTS`); a worker that dies on a case (a signal, an abort in C++)
records that case as `crash` and is replaced. Workers are renewed every `RENEW` cases so what the
compiler keeps between files (parsed sources for diagnostics) stays small. The goal is 0 of every
outcome in `fuzzing.BUGS`.
"""

from __future__ import annotations

import argparse
import collections
import json
import multiprocessing as mp
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "robust"))

import fuzzing  # noqa: E402

RENEW = 400
"""Cases one worker runs before a fresh one takes over."""


def _worker(connection, seed: int) -> None:
    """Run the cases whose indices arrive on `connection`; send back (outcome, detail, cpu, source)."""
    os.environ["MPH_CACHE_DIR"] = tempfile.mkdtemp(prefix="mph-fuzz-cache-")
    sources = fuzzing.corpus()
    while True:
        index = connection.recv()
        if index is None:
            return
        with tempfile.TemporaryDirectory(prefix="mph-fuzz-") as scratch:
            case = fuzzing.run_case(fuzzing.make_case(seed, index, sources), Path(scratch))
        connection.send((case.outcome, case.detail[-3000:], case.cpu, case.source.path.name))


class Pool:
    """Worker processes that each run one case at a time; a dead worker's case is a crash."""

    def __init__(self, workers: int, seed: int):
        self.seed = seed
        self.slots = [self._spawn() for _ in range(workers)]

    def _spawn(self):
        parent, child = mp.Pipe()
        process = mp.get_context("fork").Process(target=_worker, args=(child, self.seed), daemon=True)
        process.start()
        return {"process": process, "connection": parent, "index": None, "done": 0}

    def run(self, indices):
        """Yield (index, outcome, detail, cpu, source) for every index, in completion order."""
        pending = list(reversed(list(indices)))
        while pending or any(slot["index"] is not None for slot in self.slots):
            for slot in self.slots:
                if slot["index"] is None and pending:
                    slot["index"] = pending.pop()
                    slot["connection"].send(slot["index"])
            ready = mp.connection.wait([s["connection"] for s in self.slots if s["index"] is not None])
            for position, slot in enumerate(self.slots):
                if slot["connection"] in ready:
                    yield self._collect(position, slot)

    def _collect(self, position: int, slot):
        index = slot["index"]
        try:
            outcome, detail, cpu, source = slot["connection"].recv()
        except (EOFError, OSError):
            slot["process"].join(5)
            code = slot["process"].exitcode
            outcome, detail, cpu, source = "crash", f"the worker died (exit code {code})", 0.0, "?"
            self.slots[position] = self._spawn()
            return index, outcome, detail, cpu, source
        slot["index"], slot["done"] = None, slot["done"] + 1
        if slot["done"] >= RENEW:
            slot["connection"].send(None)
            slot["process"].join(30)
            self.slots[position] = self._spawn()
        return index, outcome, detail, cpu, source

    def close(self) -> None:
        for slot in self.slots:
            try:
                slot["connection"].send(None)
            except OSError:
                pass
            slot["process"].join(10)
            if slot["process"].is_alive():
                slot["process"].kill()


def show(seed: int, index: int) -> None:
    """Print one mutant and what the compiler answered, in this process."""
    sources = fuzzing.corpus()
    case = fuzzing.make_case(seed, index, sources)
    print(f"case {index} of seed {seed}: a mutant of {case.source.path.relative_to(fuzzing.ROOT)}"
          + (f" (compiled through {case.source.user.name})" if case.source.user else ""))
    print(case.text)
    with tempfile.TemporaryDirectory(prefix="mph-fuzz-") as scratch:
        fuzzing.run_case(case, Path(scratch))
    print(f"--> {case.outcome} ({case.cpu:.2f} s CPU)\n{case.detail}")


def report(counts: collections.Counter, bugs: list, cpu: list[float], seconds: float, first: int, n: int,
           seed: int) -> None:
    total = sum(counts.values())
    print(f"fuzz: {total} mutants (cases {first}..{first + n - 1} of seed {seed}), {seconds:.0f} s wall, "
          f"{sum(cpu):.0f} s CPU, slowest case {max(cpu, default=0):.1f} s CPU")
    for outcome in fuzzing.OUTCOMES:
        mark = "  <- bug" if outcome in fuzzing.BUGS and counts[outcome] else ""
        print(f"  {outcome:<11} {counts[outcome]:>7}{mark}")
    for index, outcome, source, detail in bugs[:20]:
        print(f"\ncase {index} ({source}): {outcome}\n{detail.strip()[-1200:]}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=1000, help="number of mutants (default 1000)")
    parser.add_argument("--start", type=int, default=0, help="first case index (slices of one long run)")
    parser.add_argument("--seed", type=int, default=18)
    parser.add_argument("--workers", type=int, default=max(1, min(2, os.cpu_count() or 1)))
    parser.add_argument("--case", type=int, default=None, help="run this one case here")
    parser.add_argument("--show", action="store_true", help="with --case: print the mutant")
    parser.add_argument("--json", default=None, metavar="FILE", help="also write the counts and bugs as JSON")
    args = parser.parse_args(argv)
    if args.case is not None:
        show(args.seed, args.case)
        return 0
    counts: collections.Counter = collections.Counter()
    bugs, cpu = [], []
    started = time.monotonic()
    pool = Pool(args.workers, args.seed)
    try:
        for index, outcome, detail, seconds, source in pool.run(range(args.start, args.start + args.n)):
            counts[outcome] += 1
            cpu.append(seconds)
            if outcome in fuzzing.BUGS:
                bugs.append((index, outcome, source, detail))
    finally:
        pool.close()
    report(counts, sorted(bugs), cpu, time.monotonic() - started, args.start, args.n, args.seed)
    if args.json:
        Path(args.json).write_text(json.dumps({"seed": args.seed, "start": args.start, "n": args.n,
                                               "counts": dict(counts), "cpu_seconds": sum(cpu),
                                               "slowest": max(cpu, default=0.0),
                                               "bugs": [list(b) for b in sorted(bugs)]}, indent=1))
    return 1 if bugs else 0


if __name__ == "__main__":
    sys.exit(main())
