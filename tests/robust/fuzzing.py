"""A seeded mutation fuzzer over the example models and the library: hostile and clumsy input.

Case `i` of seed `s` is reproducible on its own: its random generator is seeded with (s, i).
It takes one file of the corpus (an example model, or a library package compiled under the
example model that uses it), applies one to three mutations (`MUTATIONS`), and runs `mph check`'s
work in-process (`mphlang.load(...).check()`); one case in `SIMULATE_EVERY` that checks also
simulates a short stretch. Each run is under a CPU-time and memory budget (`run_case`).

The outcome of a case is one of `OUTCOMES`. A correct compiler gives only `ok`, `error` (a
`CompileError` whose diagnostics are all located), `simulated`, `sim-failed` (a failed
simulation, with its message) and `sim-slow` (a simulation still running when the CPU budget
ran out, stopped as Ctrl-C stops it: it must return its partial results, marked interrupted,
within `INTERRUPT_SECONDS`; a tiny rod in a mechanism makes the physics itself slow); `unlocated`, `internal`, `hang` and `memory` are bugs (crashes
show only in `benchmarks/fuzz.py`, which runs cases in worker processes).

    python benchmarks/fuzz.py --n 100000            # outcome counts over 10^5 mutants
    python benchmarks/fuzz.py --case 1234 --show    # the mutant of case 1234 and its answer
    pytest tests/robust/test_fuzz.py --fuzz-n 5000  # the suite's fuzz test, longer
"""

from __future__ import annotations

import random
import re
import resource
import signal
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import mphlang
from mphlang.lang import limits
from mphlang.lang.diagnostics import CompileError

ROOT = Path(__file__).resolve().parents[2]
CPU_SECONDS = 10.0
"""A case using more CPU time than this is a hang."""
MEMORY_BYTES = 2 << 30
"""A case may grow the process by this much address space; more is a memory failure."""
ELEMENTS = 20_000
"""The element limit of fuzz runs (the corpus needs a few hundred; a mutant may ask for 10^9)."""
SIMULATE_EVERY = 8
"""One case in this many that checks is simulated too (codegen and a short run cost ~1 s)."""
INTERRUPT_SECONDS = 0.5
"""CPU time an interrupted simulation may take to return its partial results."""
OUTCOMES = ("ok", "error", "simulated", "sim-failed", "sim-slow", "unlocated", "internal", "hang", "memory", "crash")
BUGS = frozenset({"unlocated", "internal", "hang", "memory", "crash"})


@dataclass(frozen=True)
class Source:
    """One file of the corpus: a model to check, or a library package to check through `user`."""

    path: Path
    user: Path | None = None
    """For a package: the example model compiled with the mutated package shadowing the original."""


def corpus() -> list[Source]:
    """The example models, and each library package with an example model that uses it."""
    models = sorted((ROOT / "models").rglob("*.mph"))
    sources = [Source(path) for path in models + sorted((Path(__file__).parent / "seeds").glob("*.mph"))]
    for package in sorted((ROOT / "library").glob("*.mph")):
        users = [m for m in models if f"{package.stem}." in m.read_text()]
        if users:
            sources.append(Source(package, users[0]))
    return sources


# ---------------------------------------------------------------- mutations

_NUMBER = re.compile(r"(?<![\w.])\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")
_NAME = re.compile(r"[A-Za-z_]\w*")
EXTREME_NUMBERS = ("0", "-1", "1e309", "1e9", "100000000", "1e-320", "2147483648", "0.5", "-0", "1000000",
                   "3", "-2.5", "1e15", "65", "7")
SNIPPETS = ("(", ")", ";", ",", "=", "[", "]", "{", "}", ".", "+", "*", "/", "^", ":", " der(", " if ",
            " then ", " else ", " end ", " for i in 1:3 loop ", " end for;", " when ", " connect(", "parameter ",
            "\x1b[2J", "sqrt(-1)", "1/0", " extends ", "/*", '"', " pre(", " sample(0, 0)", " initial()",
            " noEvent(", " time ", " :: ", "\t", "\u202e", "'q'", " annotation(experiment(StopTime=-1));",
            " Real r[100000000];", " model ", " end; ", " final ", " each ", " input ", " output ", " flow ")
KEYWORDS = ("der", "time", "end", "pre", "sample", "initial", "Real", "Integer", "model", "connect", "size",
            "sum", "fill", "zeros", "abs", "if", "for", "in", "loop", "equation", "algorithm", "protected")
OPERATORS = ("+", "-", "*", "/", "^", "<", ">=", "==", "and", "or", ".*", ":")


def mutate(text: str, rng: random.Random) -> str:
    """`text` with one to three random mutations."""
    for _ in range(rng.randint(1, 3)):
        text = rng.choice(MUTATIONS)(text, rng)
    return text


def _replace_match(text: str, pattern: re.Pattern, rng: random.Random, choose) -> str:
    matches = list(pattern.finditer(text))
    if not matches:
        return text
    match = rng.choice(matches)
    return text[:match.start()] + choose(match.group()) + text[match.end():]


def _extreme_number(text, rng):
    return _replace_match(text, _NUMBER, rng, lambda _: rng.choice(EXTREME_NUMBERS))


def _other_name(text, rng):
    names = _NAME.findall(text)
    return _replace_match(text, _NAME, rng, lambda _: rng.choice(names)) if names else text


def _keyword_name(text, rng):
    return _replace_match(text, _NAME, rng, lambda _: rng.choice(KEYWORDS))


def _swap_operator(text, rng):
    return _replace_match(text, re.compile(r"[-+*/^<>]|==|>=|<="), rng, lambda _: rng.choice(OPERATORS))


def _lines_op(text, rng):
    lines = text.split("\n")
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    kind = rng.randrange(4)
    if kind == 0:
        del lines[i]
    elif kind == 1:
        lines.insert(i, lines[j])
    elif kind == 2:
        lines[i], lines[j] = lines[j], lines[i]
    else:
        lines[i] = lines[i] * rng.randint(2, 4)
    return "\n".join(lines)


def _delete_slice(text, rng):
    if not text:
        return text
    start = rng.randrange(len(text))
    return text[:start] + text[start + rng.randint(1, 30):]


def _insert_snippet(text, rng):
    at = rng.randrange(len(text) + 1)
    return text[:at] + rng.choice(SNIPPETS) + text[at:]


def _replace_char(text, rng):
    if not text:
        return text
    at = rng.randrange(len(text))
    return text[:at] + chr(rng.choice([rng.randint(32, 126), rng.randint(0, 31), rng.randint(128, 0x2FF)])) \
        + text[at + 1:]


def _deep_nesting(text, rng):
    """A number or name replaced by a deep or long expression (nesting, sums, calls)."""
    depth = rng.choice([10, 100, 250, 1000, 3000])
    shape = rng.randrange(4)

    def deep(atom: str) -> str:
        if shape == 0:
            return "(" * depth + atom + ")" * depth
        if shape == 1:
            return " + ".join([atom] * depth)
        if shape == 2:
            return "sin(" * depth + atom + ")" * depth
        return "-(" * depth + atom + ")" * depth
    return _replace_match(text, rng.choice([_NUMBER, _NAME]), rng, deep)


def _big_size(text, rng):
    return _replace_match(text, re.compile(r"\[(\w+)\]"), rng, lambda _: f"[{rng.choice(EXTREME_NUMBERS)}]")


HOSTILE_DECLARATIONS = (
    "Real q[-1];", "parameter Integer n = -3; Real v[n];", "Real w[2, 0];", "parameter Real a[:] = {};",
    "parameter Real b[2] = {1, 2, 3};", "Real c = fill(1, 1000000000);", "Real d[3] = ones(100000, 100000);",
    "parameter Real e = 1/0;", "parameter Real f = mod(1, 0);", "parameter Integer g = div(7, 0);",
    "Real h = size(time, 5);", "Real k[2] = linspace(0, 1, -5);", "parameter Real m = 0^(-1);",
    "Real o = transpose(1);", "Real r[3] = cross({1, 2}, {3});", "parameter Real s = acos(2);",
    "parameter Real t0 = log(-1);", "Real u1(start = sqrt(-2));", "Real u2(nominal = 0);",
    "parameter Real p1 = p1 + 1;", "parameter Integer big = 2147483647 * 2147483647;",
    "Real z = identity(3) * {1, 2};", "discrete Real dz(start = 0);", "input Real uu;", "output Real yy;",
    "parameter Real tab[2, 2] = [1, 2; 3];", "Real q2 = if time > 1 then {1, 2} else 3;",
    "parameter Real big2 = 1e308 * 10;", "Real x3[1000000];", "constant Real c1 = time;",
    "parameter Real p2(min = 1, max = 0) = 0.5;", "Real s2 = sum(i for i in 1:100000000);",
    "type EE = enumeration(a, b); EE ee = EE.c;", "type EE = enumeration(a, b); Real ee = EE.a * 2;",
    "type EE = enumeration(a, b); parameter EE pe = 1;", "type EE = enumeration(a, a, max);",
    "type EE = enumeration(a, b); Real ve[EE] = {1, 2, 3};", "type EE = enumeration(:); EE ee;",
    "record RR Real a; Real b = 1; end RR; RR rr = RR(time);", "record RR Real a; end RR; RR rr = RR(b = 1);",
    "record RR Real a; end RR; Real xr = RR(1) + 1;", "record RR Real a; end RR; RR rr = 3;",
    "record RR Real a; end RR; RR r1(a = time); RR r2 = r1; Real bad = sin(r2);",
    "record RR Real a; end RR; RR rs[2] = {RR(1)};",
    "Real cc if time > 1;", "Real cc if {true};", "parameter Boolean bc = false; Real cc = 1 if bc; Real dc = cc;",
    "model MA Real x = 1; end MA; model MB Real y; end MB; replaceable MA ma constrainedby MB;",
    "model MA Real x = 1; end MA; model MH MA a; end MH; MH mh(redeclare Real a);",
    "model MA Real x = 1; end MA; model MH replaceable MA a; end MH; MH mh(redeclare MH a);",
    "model MA replaceable model B = MA; B b; end MA;", "replaceable model MR Real x; end MR; extends MR;",
    "model MA replaceable Real x = 1; end MA; MA ma(redeclare model x = MA);",
    "model MA replaceable model B Real x; end B; end MA; extends MA; model extends C end C;",
    "model MA replaceable model B Real x; end B; end MA; extends MA; model extends B(y = 1) end B;",
    "package PP replaceable model L = Real; end PP; package PQ = PP(redeclare model L = PQ); PQ.L lq;",
    "connector SC flow Real m; stream Real h; end SC; SC sc; Real hs = inStream(sc.h);",
    "connector SC flow Real m; stream Real h; end SC; SC sc; Real hs = actualStream(sc.m);",
    "connector SC Real p; stream Real h; end SC; SC sc;", "stream Real sx;",
    "type TA extends Real; function equalityConstraint input TA a; input TA b; output Real r[0]; algorithm "
    "end equalityConstraint; end TA; TA ta;",
    "type TB extends Real; end TB; TB tb = time;", "Real a2[a2];",
    "expandable connector EB end EB; EB eb; Real rb = eb.missing;",
    "expandable connector EB Real d; end EB; EB eb(d = 1);",
)
HOSTILE_EQUATIONS = (
    "x = 1/0;", "der(time) = 1;", "time = 1;", "connect(x, x);", "der(der(der(q))) = q;", "0 = 0;",
    "when sample(0, -1) then end when;", "when sample(0, 0) then end when;", "assert(false, \"x\");",
    "terminate(\"now\");", "reinit(time, 1);", "for i in 1:0 loop end for;", "for i in 3:-1:1 loop end for;",
    "for i in {1, 2}, j in 1:i loop end for;", "x = pre(x);", "y = zeros(-1);", "a[0] = 1;",
    "a[end + 1] = 1;", "if time > 1 then x = 1; end if;", "when time > 1 then x = 1; end when;",
    "sqrt(-1) = y;", "y = noEvent(y);", "y = smooth(-1, y);", "y = homotopy();", "y = der(1);",
    "y = delay(y, -1);", "y = 1e309;", "y = 10^400;", "y = 1/(time - 1);", "y = log(time - 1);",
    "y = asin(time);", "y = sqrt(1 - time);", "der(y) = y^2 + 1;", "der(y) = exp(1000 * y);",
    "Connections.root(x);", "Connections.branch(x, y);", "Connections.potentialRoot(x, -1);",
    "y = if Connections.isRoot(x) then 1 else 0;", "y = inStream(x);", "connect(x, bus.x);",
)


def _hostile_snippet(text, rng):
    """A hostile declaration after a class header, or a hostile equation after `equation`."""
    if rng.random() < 0.5:
        spots = [m.end() for m in re.finditer(r"\bequation\b", text)]
        snippet = rng.choice(HOSTILE_EQUATIONS)
    else:
        spots = [m.end() for m in re.finditer(r"\b(?:model|block|connector|record)\s+\w+[^\n]*\n", text)]
        snippet = rng.choice(HOSTILE_DECLARATIONS)
    if not spots:
        return text
    at = rng.choice(spots)
    return text[:at] + "\n  " + snippet + "\n" + text[at:]


MUTATIONS = (_extreme_number, _extreme_number, _other_name, _keyword_name, _swap_operator, _lines_op,
             _lines_op, _delete_slice, _insert_snippet, _replace_char, _deep_nesting, _big_size,
             _hostile_snippet, _hostile_snippet, _hostile_snippet)


# ---------------------------------------------------------------- running a case


@dataclass
class Case:
    """One fuzz case and what became of it."""

    index: int
    source: Source
    text: str
    outcome: str = ""
    detail: str = ""
    cpu: float = 0.0


def make_case(seed: int, index: int, sources: list[Source]) -> Case:
    """The mutant of case `index` (deterministic in `seed` and `index`)."""
    rng = random.Random(f"{seed}:{index}")
    source = rng.choice(sources)
    return Case(index, source, mutate(source.path.read_text(), rng))


class _CpuExceeded(BaseException):
    """Raised by SIGPROF: the case used up its CPU seconds (a BaseException, so no `except
    Exception` in the compiler swallows it)."""


def run_case(case: Case, folder: Path, simulate: bool | None = None) -> Case:
    """Check (and sometimes simulate) `case` in-process under the CPU and memory budget."""
    path, libs = _write(case, folder)
    simulate = case.index % SIMULATE_EVERY == 0 if simulate is None else simulate
    previous_limits = limits.configure(elements=ELEMENTS)
    restore = _budget()
    started = time.process_time()
    try:
        case.outcome, case.detail = _check_and_run(path, libs, simulate)
    except _CpuExceeded:
        case.outcome, case.detail = "hang", f"more than {CPU_SECONDS:g} s of CPU"
    except MemoryError:
        case.outcome, case.detail = "memory", "MemoryError"
    except RecursionError:
        case.outcome, case.detail = "internal", traceback.format_exc(limit=-8)
    finally:
        case.cpu = time.process_time() - started
        restore()
        limits.restore(previous_limits)
    return case


def _write(case: Case, folder: Path) -> tuple[Path, list[str]]:
    if case.source.user is None:
        path = folder / case.source.path.name
        path.write_text(case.text, errors="surrogateescape")
        return path, []
    libdir = folder / "lib"
    libdir.mkdir(exist_ok=True)
    (libdir / case.source.path.name).write_text(case.text, errors="surrogateescape")
    path = folder / case.source.user.name
    path.write_text(case.source.user.read_text())
    return path, [str(libdir)]


def _check_and_run(path: Path, libs: list[str], simulate: bool) -> tuple[str, str]:
    model = mphlang.load(path, libs=libs)
    try:
        model.check()
    except CompileError as err:
        unlocated = [d for d in err.diagnostics if d.span is None]
        return ("unlocated", str(err)[:2000]) if unlocated or not err.diagnostics else ("error", "")
    except Exception:  # noqa: BLE001 - every other exception is what the fuzzer looks for
        return "internal", traceback.format_exc(limit=-8)
    if not simulate:
        return "ok", ""
    try:
        _ = model.system  # compiled under the plain budget: only the run itself is interrupted
    except CompileError as err:
        return ("error", "") if all(d.span is not None for d in err.diagnostics) else ("unlocated", str(err))
    except Exception:  # noqa: BLE001
        return "internal", traceback.format_exc(limit=-8)
    _BUDGET_STATE["interruptible"] = True
    try:
        return _simulate(model)
    finally:
        _BUDGET_STATE["interruptible"] = False


def _simulate(model) -> tuple[str, str]:
    try:
        stop = model.flat.experiment.get("StopTime", 1.0)
        start = model.flat.experiment.get("StartTime", 0.0)
        result = model.simulate(stop=start + min(stop - start, 0.2 * (stop - start) + 1e-3), points=50)
    except CompileError as err:
        return ("error", "") if all(d.span is not None for d in err.diagnostics) else ("unlocated", str(err))
    except mphlang.ModelUsageError as err:
        return "sim-failed", str(err)
    except KeyboardInterrupt:  # the run should have returned its partial results instead
        return "internal", "Ctrl-C escaped the simulation:\n" + traceback.format_exc(limit=-8)
    except Exception:  # noqa: BLE001
        return "internal", traceback.format_exc(limit=-8)
    if result.status == "interrupted":
        return "sim-slow", result.message
    return ("simulated", "") if result.status != "failed" else ("sim-failed", result.message)


_BUDGET_STATE: dict = {}
"""`interruptible`: the CPU timer stops a simulation as Ctrl-C would (once) instead of failing the case."""


def _budget():
    """Arm the CPU timer and the address-space cap; returns the function that disarms them."""
    _BUDGET_STATE.update(interruptible=False)

    def expired(signum, frame):
        if _BUDGET_STATE.pop("interruptible", False):  # a running simulation: Ctrl-C, then a short grace
            signal.setitimer(signal.ITIMER_PROF, INTERRUPT_SECONDS)
            raise KeyboardInterrupt
        raise _CpuExceeded()

    previous = signal.signal(signal.SIGPROF, expired)
    signal.setitimer(signal.ITIMER_PROF, CPU_SECONDS)
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    try:
        with open("/proc/self/statm") as handle:
            held = int(handle.read().split()[0]) * resource.getpagesize()
        resource.setrlimit(resource.RLIMIT_AS, (held + MEMORY_BYTES, hard))
    except (OSError, ValueError):
        pass

    def restore():
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, previous)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
    return restore


def run_many(seed: int, indices, sources: list[Source] | None = None):
    """Yield each case of `indices`, run in a scratch folder of its own."""
    sources = sources or corpus()
    for index in indices:
        with tempfile.TemporaryDirectory(prefix="mph-fuzz-") as scratch:
            yield run_case(make_case(seed, index, sources), Path(scratch))
