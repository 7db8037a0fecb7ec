"""Run the Modelica Compliance suite test by test and count the outcomes per chapter.

    python benchmarks/compliance.py PATH_TO_SUITE [--jobs 2] [--timeout 60] [--only Chapter[/Sub]]
                                    [--json OUT.json] [--markdown OUT.md] [--failures]

PATH_TO_SUITE is a checkout of github.com/modelica/Modelica-Compliance (the folder holding
`ModelicaCompliance/`, or that folder itself); it is never part of this repository. Every
test is one class of the library whose annotation reads
`__ModelicaAssociation(TestCase(shouldPass = true|false, ...))`. Each is loaded the way a
user loads it (`mphlang.load(test_file, full_name)`: the `within` clause finds the library
root), compiled and, when that succeeds, simulated with its experiment annotation.

Outcomes:
- should pass: `pass` (compiled and simulated), `unsupported` (refused for a construct outside
  the subset, EP014), `refused` (another compile error), `failed` (the simulation failed),
  `error` (an internal error, an unlocated diagnostic, a time-out or a crash).
- should fail: `refused` (a located compile error, or a run-time failure such as a failing
  `assert`), `unsupported` (refused, but only for a construct outside the subset), `accepted`
  (compiled and simulated: wrong), `error` as above.

Tests run in worker processes (one per `--jobs`) that import mphlang once; a test over
`--timeout` seconds or over `--memory` MiB is stopped and its worker replaced. The generated
code cache is a fresh temporary folder, so every run compiles from scratch.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import re
import sys
import tempfile
import time
from collections import Counter, defaultdict
from dataclasses import asdict, dataclass
from multiprocessing.connection import wait
from pathlib import Path

TEST_CASE = re.compile(r"__ModelicaAssociation\s*\(\s*TestCase\s*\(\s*shouldPass\s*=\s*(true|false)")
SECTION = re.compile(r"section\s*=\s*\{([^}]*)\}")
WITHIN = re.compile(r"^\s*within\s+([\w.]+)\s*;", re.M)
UNSUPPORTED_CODES = {"EP014"}
"""Diagnostic codes that mean "a Modelica construct outside the .mph subset"."""
STARTUP_SECONDS = 300
"""A new worker imports the compiler before its first test (not counted in the test's time limit)."""
PASS_OUTCOMES = ("pass", "unsupported", "refused", "failed", "error")
FAIL_OUTCOMES = ("refused", "unsupported", "accepted", "error")


@dataclass(frozen=True)
class TestCase:
    """One compliance test: its file, its class and what it expects."""

    path: str
    name: str
    """Full class name, e.g. `ModelicaCompliance.Algorithms.Assert.AssertError`."""
    chapter: str
    """The first package below ModelicaCompliance (`Algorithms`, `Arrays`, ...)."""
    should_pass: bool
    sections: str
    """The MLS sections the test is about, as written (`"8.3.7", "11.2.8.2"`)."""


@dataclass
class Outcome:
    """What happened to one test."""

    test: TestCase
    outcome: str
    """One of PASS_OUTCOMES or FAIL_OUTCOMES, depending on `test.should_pass`."""
    detail: str = ""
    """The first diagnostic or failure message (one line)."""
    code: str = ""
    """Its error code, when there is one."""
    seconds: float = 0.0


# ---------------------------------------------------------------- discovery


def suite_folder(path: Path) -> Path:
    """The `ModelicaCompliance` folder of a checkout (or the folder itself)."""
    for candidate in (path, path / "ModelicaCompliance"):
        if (candidate / "package.mo").is_file() and candidate.name == "ModelicaCompliance":
            return candidate
    raise SystemExit(f"{path}: no ModelicaCompliance/package.mo (give the Modelica-Compliance checkout)")


def discover(folder: Path) -> list[TestCase]:
    """Every test class of the suite, sorted by name (one class per file, `within` gives its package)."""
    tests = []
    for path in sorted(folder.rglob("*.mo")):
        if path.name == "package.mo":
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        marker = TEST_CASE.search(text)
        within = WITHIN.search(text)
        if marker is None or within is None:
            continue
        section = SECTION.search(text[marker.start():])
        chapter = path.relative_to(folder).parts[0]
        tests.append(TestCase(str(path), f"{within.group(1)}.{path.stem}", chapter,
                              marker.group(1) == "true", section.group(1).strip() if section else ""))
    return tests


# ---------------------------------------------------------------- one test, in a worker


def run_test(test: TestCase) -> Outcome:
    """Compile and simulate one test in this process and classify what happened."""
    import mphlang
    from mphlang.lang.diagnostics import CompileError

    started = time.perf_counter()
    try:
        model = mphlang.load(test.path, _model_name(test))
        model.flat  # noqa: B018 - compile stage by stage, so a failure names its stage
        result = model.simulate()
    except CompileError as err:
        return _refusal(test, err.diagnostics, time.perf_counter() - started)
    except Exception as exc:  # noqa: BLE001 - an internal error is an outcome to count
        return Outcome(test, "error", f"{type(exc).__name__}: {_one_line(str(exc))}", "internal",
                       time.perf_counter() - started)
    seconds = time.perf_counter() - started
    if result.status == "failed":
        outcome = "refused" if not test.should_pass else "failed"
        return Outcome(test, outcome, _one_line(result.message), "run", seconds)
    return Outcome(test, "pass" if test.should_pass else "accepted", "", "", seconds)


def _model_name(test: TestCase) -> str | None:
    """The test's class, or None for a test that is a package: its model is the file's default one."""
    from mphlang.lang.parser import parse_file

    classes = parse_file(test.path).classes
    return None if classes and classes[0].restriction == "package" else test.name


def _refusal(test: TestCase, diagnostics, seconds: float) -> Outcome:
    errors = [d for d in diagnostics if d.severity == "error"] or list(diagnostics)
    first = errors[0] if errors else None
    detail = f"{first.span}: {first.message}" if first is not None and first.span else (
        first.message if first is not None else "no diagnostic")
    if first is None or any(d.span is None for d in errors):
        return Outcome(test, "error", "unlocated: " + _one_line(detail), first.code if first else "", seconds)
    if all(d.code in UNSUPPORTED_CODES for d in errors):
        return Outcome(test, "unsupported", _one_line(detail), first.code, seconds)
    return Outcome(test, "refused", _one_line(detail), first.code, seconds)


def _one_line(text: str, limit: int = 200) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def _worker(conn, memory_mb: int) -> None:
    """Run the tests sent over `conn` one at a time; the address space is capped at `memory_mb`."""
    import resource

    if memory_mb > 0:
        limit = memory_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import mphlang.session  # noqa: F401 - import the compiler once, not per test

    conn.send("ready")
    while True:
        test = conn.recv()
        if test is None:
            return
        try:
            outcome = run_test(test)
        except MemoryError:
            outcome = Outcome(test, "error", f"over {memory_mb} MiB of memory", "memory")
        conn.send(outcome)


# ---------------------------------------------------------------- the pool


class Worker:
    """One worker process and the test it is running."""

    def __init__(self, memory_mb: int) -> None:
        self.conn, child = multiprocessing.Pipe()
        self.process = multiprocessing.Process(target=_worker, args=(child, memory_mb), daemon=True)
        self.process.start()
        child.close()
        if not self.conn.poll(STARTUP_SECONDS) or self.conn.recv() != "ready":
            self.stop()
            raise SystemExit(f"a worker did not start within {STARTUP_SECONDS} s")
        self.test: TestCase | None = None
        self.deadline = 0.0
        self.started = 0.0

    def start(self, test: TestCase, timeout: float) -> None:
        self.test, self.started = test, time.perf_counter()
        self.deadline = self.started + timeout
        self.conn.send(test)

    def stop(self) -> None:
        """End this worker's process (ours, by its handle)."""
        self.process.kill()
        self.process.join()
        self.conn.close()


class _Stopped:
    """The place of a worker that was stopped when no test was left for a replacement."""

    test = None
    process = None


def run_all(tests: list[TestCase], jobs: int, timeout: float, memory_mb: int, report) -> list[Outcome]:
    """Every test through a pool of `jobs` workers; `report(outcome)` after each."""
    pending = list(reversed(tests))
    workers = [Worker(memory_mb) for _ in range(max(1, min(jobs, len(tests))))]
    outcomes: list[Outcome] = []
    try:
        while pending or any(w.test is not None for w in workers):
            for worker in workers:
                if worker.test is None and pending:
                    worker.start(pending.pop(), timeout)
            busy = [w for w in workers if w.test is not None]
            left = max(0.0, min(w.deadline for w in busy) - time.perf_counter())
            ready = wait([w.conn for w in busy], timeout=left)
            for index, worker in enumerate(workers):
                if worker.test is None:
                    continue
                outcome = _collect(worker, ready, timeout, memory_mb)
                if outcome is None:
                    continue
                outcomes.append(outcome)
                report(outcome)
                if outcome.code in ("timeout", "crash"):
                    worker.stop()
                    workers[index] = Worker(memory_mb) if pending else _Stopped()
                else:
                    worker.test = None
    finally:
        for worker in workers:
            if worker.process is not None and worker.process.is_alive():
                worker.conn.send(None)
                worker.process.join(timeout=5)
                if worker.process.is_alive():
                    worker.stop()
    return outcomes


def _collect(worker: Worker, ready, timeout: float, memory_mb: int) -> Outcome | None:
    """The outcome of `worker`'s test if it has one now (answered, timed out or crashed), else None."""
    test = worker.test
    if worker.conn in ready:
        try:
            return worker.conn.recv()
        except (EOFError, OSError):
            return Outcome(test, "error", f"the worker died (exit {worker.process.exitcode}; "
                           f"memory limit {memory_mb} MiB)", "crash", time.perf_counter() - worker.started)
    if time.perf_counter() >= worker.deadline:
        return Outcome(test, "error", f"over the {timeout:g} s limit", "timeout", timeout)
    return None


# ---------------------------------------------------------------- tables


def tally(outcomes: list[Outcome]) -> dict[str, dict[str, Counter]]:
    """chapter -> {"pass": Counter of should-pass outcomes, "fail": Counter of should-fail outcomes}."""
    table: dict[str, dict[str, Counter]] = defaultdict(lambda: {"pass": Counter(), "fail": Counter()})
    for outcome in outcomes:
        table[outcome.test.chapter]["pass" if outcome.test.should_pass else "fail"][outcome.outcome] += 1
        table["total"]["pass" if outcome.test.should_pass else "fail"][outcome.outcome] += 1
    return table


def markdown_table(outcomes: list[Outcome]) -> str:
    """Per chapter: should-pass tests by outcome, should-fail tests by outcome, and the totals."""
    table = tally(outcomes)
    head = ("| chapter | should pass | " + " | ".join(PASS_OUTCOMES) + " | should fail | "
            + " | ".join(FAIL_OUTCOMES) + " |")
    rows = [head, "|" + "---|" * (3 + len(PASS_OUTCOMES) + len(FAIL_OUTCOMES))]
    for chapter in sorted(c for c in table if c != "total") + ["total"]:
        good, bad = table[chapter]["pass"], table[chapter]["fail"]
        cells = [f"**{chapter}**" if chapter == "total" else chapter, str(sum(good.values()))]
        cells += [str(good[o]) for o in PASS_OUTCOMES] + [str(sum(bad.values()))]
        cells += [str(bad[o]) for o in FAIL_OUTCOMES]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def summary(outcomes: list[Outcome]) -> str:
    """The goal figures: share of should-pass tests passing, of should-fail refused, internal errors."""
    total = tally(outcomes)["total"]
    good, bad = total["pass"], total["fail"]
    n_good, n_bad = sum(good.values()), sum(bad.values())
    refused = bad["refused"] + bad["unsupported"]
    return (f"should pass: {good['pass']}/{n_good} pass ({_percent(good['pass'], n_good)}); "
            f"should fail: {refused}/{n_bad} refused ({_percent(refused, n_bad)}), "
            f"{bad['refused']} for a semantic error; "
            f"errors (internal, unlocated, time-out): {good['error'] + bad['error']}")


def _percent(part: int, whole: int) -> str:
    return f"{100.0 * part / whole:.0f} %" if whole else "-"


def failures(outcomes: list[Outcome]) -> str:
    """Every test that did not do what it should, grouped by outcome, with its first message."""
    wrong = [o for o in outcomes if o.outcome != ("pass" if o.test.should_pass else "refused")]
    lines = []
    for outcome in sorted(wrong, key=lambda o: (o.outcome, o.code, o.test.name)):
        expect = "pass" if outcome.test.should_pass else "fail"
        lines.append(f"[{outcome.outcome}/{expect}] {outcome.test.name} ({outcome.test.sections}): {outcome.detail}")
    return "\n".join(lines)


# ---------------------------------------------------------------- command line


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("suite", type=Path, help="a checkout of github.com/modelica/Modelica-Compliance")
    parser.add_argument("--jobs", type=int, default=2, help="tests run at once (default 2)")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds per test (default 60)")
    parser.add_argument("--memory", type=int, default=3000, help="MiB of address space per worker (0: no cap)")
    parser.add_argument("--only", action="append", default=[], metavar="PATH",
                        help="only tests under this chapter or package, e.g. Classes or Classes/Enumeration")
    parser.add_argument("--json", type=Path, help="write every outcome here")
    parser.add_argument("--markdown", type=Path, help="write the table here")
    parser.add_argument("--failures", action="store_true", help="list every test that did not do what it should")
    parser.add_argument("--quiet", action="store_true", help="no line per test")
    return parser.parse_args(argv)


def selected(tests: list[TestCase], folder: Path, only: list[str]) -> list[TestCase]:
    """The tests under the `--only` paths (all without)."""
    if not only:
        return tests
    prefixes = [str(folder / p.strip("/")) for p in only]
    return [t for t in tests if any(t.path == p + ".mo" or t.path.startswith(p + os.sep) for p in prefixes)]


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    folder = suite_folder(args.suite.resolve())
    tests = selected(discover(folder), folder, args.only)
    os.environ.setdefault("MPH_CACHE_DIR", tempfile.mkdtemp(prefix="mph-compliance-"))
    started = time.perf_counter()

    def report(outcome: Outcome) -> None:
        if not args.quiet:
            print(f"{outcome.outcome:11} {outcome.seconds:6.2f} s  {outcome.test.name}", flush=True)

    outcomes = run_all(tests, args.jobs, args.timeout, args.memory, report)
    outcomes.sort(key=lambda o: o.test.name)
    table = markdown_table(outcomes)
    print(f"\n{len(outcomes)} tests in {time.perf_counter() - started:.0f} s\n\n{table}\n{summary(outcomes)}")
    if args.failures:
        print("\n" + failures(outcomes))
    if args.markdown:
        args.markdown.write_text(table + "\n" + summary(outcomes) + "\n")
    if args.json:
        args.json.write_text(json.dumps([asdict(o) for o in outcomes], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
