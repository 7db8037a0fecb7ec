"""The fuzzer in the suite: seeded mutants of the example models and the library (`fuzzing.py`).

Every mutant must get a located `CompileError`, a correct check, or a simulation that succeeds or
fails with a message, within the CPU and memory budget of `fuzzing.run_case`; a traceback, a
diagnostic without a location, a hang or a memory blow-up fails the test and names the case, so
`python benchmarks/fuzz.py --case N --seed S --show` reproduces it. The default is a few hundred
mutants in batches (each a test of its own, under 20 s on an idle machine); `--fuzz-n 5000` runs
more, `--fuzz-seed` others.
"""

from __future__ import annotations

import collections

import fuzzing
import pytest

BATCH = 50
SIMULATE_EVERY = 25
"""In the suite, one checked mutant in this many is simulated (the benchmark simulates more)."""


def pytest_generate_tests(metafunc):
    if "batch" in metafunc.fixturenames:
        count = metafunc.config.getoption("--fuzz-n")
        batches = [range(start, min(start + BATCH, count)) for start in range(0, count, BATCH)]
        metafunc.parametrize("batch", batches, ids=[f"cases{b.start}-{b.stop - 1}" for b in batches])


@pytest.fixture(scope="module")
def sources():
    return fuzzing.corpus()


@pytest.fixture(autouse=True)
def scratch_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path / "cache"))


def test_mutants_get_located_answers_within_budget(batch, sources, request, tmp_path):
    seed = request.config.getoption("--fuzz-seed")
    outcomes = collections.Counter()
    bugs = []
    for index in batch:
        folder = tmp_path / str(index)
        folder.mkdir()
        case = fuzzing.make_case(seed, index, sources)
        fuzzing.run_case(case, folder, simulate=index % SIMULATE_EVERY == 0)
        outcomes[case.outcome] += 1
        if case.outcome in fuzzing.BUGS:
            bugs.append(f"case {index} ({case.source.path.name}): {case.outcome}, {case.cpu:.1f} s\n{case.detail}")
    assert not bugs, f"seed {seed}: " + "\n\n".join(bugs)
    assert sum(outcomes.values()) == len(batch) and outcomes["error"] + outcomes["ok"] > 0


def test_mutations_are_deterministic(sources):
    first = [fuzzing.make_case(7, i, sources).text for i in range(20)]
    assert first == [fuzzing.make_case(7, i, sources).text for i in range(20)]
    assert len(set(first)) == 20  # and they differ from each other


def test_the_budget_stops_a_hang_and_a_blow_up(tmp_path, monkeypatch):
    monkeypatch.setattr(fuzzing, "CPU_SECONDS", 0.5)
    endless = fuzzing.Case(0, fuzzing.Source(tmp_path / "M.mph"), "model M\n  Real x = time;\nend M;\n")
    monkeypatch.setattr(fuzzing, "_check_and_run", lambda *args: _spin())
    assert fuzzing.run_case(endless, tmp_path).outcome == "hang"
    monkeypatch.setattr(fuzzing, "_check_and_run", lambda *args: bytearray(4 << 30))
    assert fuzzing.run_case(endless, tmp_path).outcome == "memory"


def _spin():
    while True:
        pass
