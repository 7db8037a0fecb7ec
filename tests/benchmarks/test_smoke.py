"""Smoke test of benchmarks/run.py at N = 10: it runs, and its table and JSON hold sane numbers.

Never a timed pass/fail: the assertions are on structure and on values that do not depend
on the machine's speed (equation counts, agreement with scipy, positivity of timings).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MODELS = ["CascadedFirstOrder", "RCLadder"]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    cmd = [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--max-n", "10", "--only", ",".join(MODELS),
           "--no-peers", "--case-timeout", "60", "--json", str(out / "r.json"), "--markdown", str(out / "r.md"),
           "--plot", str(out / "r.png")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "r.json").read_text()), (out / "r.md").read_text(), out / "r.png"


def _ours(report, model):
    return next(r for r in report["records"] if r["model"] == model and r["kind"] == "ours")


def test_every_stage_is_timed(report):
    data, _, _ = report
    for model in MODELS:
        record = _ours(data, model)
        assert record["status"] == "success", record.get("message")
        for stage in ("parse", "flatten", "discrete", "alias", "graph", "regularity", "references", "pantelides",
                      "differentiate", "dummy_derivatives", "matching", "blt", "tearing", "init_analysis", "codegen", "build",
                      "initialization", "simulation"):
            assert record["stages"][stage] >= 0.0
        assert record["solver_stats"]["steps"] > 0
        assert record["peak_mb_total"] > record["baseline_mb"] > 0


def test_equation_counts(report):
    """Cascaded lags: N differential equations plus u = 1, which alias elimination removes."""
    data, _, _ = report
    lags = _ours(data, "CascadedFirstOrder")
    assert (lags["equations_flat"], lags["equations_alias"], lags["n_system"]) == (11, 10, 10)
    ladder = _ours(data, "RCLadder")
    assert ladder["equations_alias"] < ladder["equations_flat"]  # connections create aliases


def test_ours_agrees_with_scipy(report):
    """The last lag at t = 2: both within 1e-4 of the exact 1 - e^{-20} sum_{k<10} 20^k/k! (Erlang CDF)."""
    import math

    data, _, _ = report
    exact = 1 - math.exp(-20) * sum(20.0 ** k / math.factorial(k) for k in range(10))
    ours = _ours(data, "CascadedFirstOrder")["final"]["x[10]"]
    scipy = next(r for r in data["records"] if r["model"] == "CascadedFirstOrder" and r["kind"] == "scipy")
    assert ours == pytest.approx(exact, abs=1e-4)
    assert scipy["methods"]["BDF"]["final"]["x[10]"] == pytest.approx(exact, abs=1e-4)


def test_table_and_plot(report):
    _, text, png = report
    assert "| CascadedFirstOrder | 10 |" in text and "### Log-log slopes" in text
    assert png.read_bytes()[:4] == b"\x89PNG"
