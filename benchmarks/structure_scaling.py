"""Seconds per structural-analysis step against model size (issue 4).

    python benchmarks/structure_scaling.py [--max-n 10000] [--case-timeout 300] [--json OUT]

Mass chain and RC ladder (component models, many aliases) and the chain of spring-coupled
Cartesian pendulums (index 3 at every link) at N = 10, 100, 1000, 10000 (and 100000 for the
first two with --max-n 100000). Seconds are CPU seconds of the worker (time.process_time), which
other load on the machine disturbs less than wall time (also recorded, as `wall`).
Each N runs in a subprocess with a time limit; parse and
flatten are timed too but are not structure steps. The steps are those of
`compiler.structure.analyze.analyze` (`analyze.STEPS`, timed through its `timer`): discrete
definitions, alias elimination, graph (variable space and bipartite graph), regularity check,
reference-potential check, Pantelides, differentiation of the equations it chose, start point,
dummy derivatives (with the numeric Jacobian), matching of the index-1 system, BLT, tearing
(and block kinds), initialization analysis; then closed-form elimination
(`codegen.solver_system`, which code generation runs first).
Goals: log-log slope <= 1.1 for the structure stage overall, <= 1.2 for every step.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import StageClock, last_decade_slope, loglog_slope, subprocess_env, write_model_for_n  # noqa: E402
from measure import STRUCTURE_STEPS, alias_equations, structure_steps  # noqa: E402

MODELS = ["MassChain", "RCLadder", "PendulumChain"]
SIZES = [10, 100, 1000, 10000, 100000]
STEPS = [*STRUCTURE_STEPS, "closed_form"]


def worker(name: str, n: int, out: str) -> None:
    """Parse, flatten and run the structure steps; write the timings after every step."""
    from mphlang.compiler.codegen import solver_system
    from mphlang.compiler.flatten import flatten
    from mphlang.lang.parser import parse_file
    from mphlang.library import library_roots

    record = {"model": name, "n": n, "status": "running"}

    def flush(stage):
        record["seconds"], record["wall"], record["last_stage"] = dict(clock.cpu), dict(clock.seconds), stage
        Path(out).write_text(json.dumps(record))

    clock = StageClock(on_stage=flush)
    with tempfile.TemporaryDirectory() as tmp:
        path = write_model_for_n(name, n, Path(tmp))
        module = clock.run("parse", parse_file, str(path))
        libs = [str(r) for r in library_roots([str(path.parent)])[:-1]]
        flat = clock.run("flatten", flatten, module, None, libs=libs)
    record["equations"] = len(flat.equations)
    structured = structure_steps(flat, clock)
    record["equations_alias"] = alias_equations(structured)
    clock.run("closed_form", solver_system, structured)
    record.update(index=structured.index, states=len(structured.layout.states), status="success",
                  structure_s=sum(clock.cpu.get(s, 0.0) for s in STEPS), structure_wall_s=clock.total(STEPS))
    flush("done")


def run_case(name: str, n: int, timeout: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "case.json")
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", name, str(n), out]
        start = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=subprocess_env())
            status = None if proc.returncode == 0 else "error: " + (proc.stderr.strip().splitlines() or ["?"])[-1][:200]
        except subprocess.TimeoutExpired:
            status = f"timeout after {timeout:.0f} s"
        record = json.loads(Path(out).read_text()) if os.path.exists(out) else {"model": name, "n": n}
    record["wall_s"] = time.perf_counter() - start
    if status:
        record["status"] = status
    return record


def slope_rows(records: list[dict]) -> list[dict]:
    """Per model: last-decade and fitted (N >= 100) slopes of every step and of the whole structure stage."""
    rows = []
    for name in [m for m in MODELS if any(r["model"] == m for r in records)]:
        done = sorted((r for r in records if r["model"] == name and r.get("status") == "success"),
                      key=lambda r: r["n"])
        ns = [r["n"] for r in done]
        row = {"model": name, "range": f"{ns[-2]}-{ns[-1]}" if len(ns) > 1 else ""}
        for step in [*STEPS, "structure"]:
            values = [r.get("structure_s") if step == "structure" else r["seconds"].get(step) for r in done]
            row[step] = last_decade_slope(ns, values)
            big = [(n, v) for n, v in zip(ns, values) if n >= 100]
            row[step + "_fit"] = loglog_slope([n for n, _ in big], [v for _, v in big])
        rows.append(row)
    return rows


def _fmt(value, digits=3) -> str:
    return "–" if value is None else f"{value:.{digits}g}"


def markdown(records: list[dict], rows: list[dict]) -> str:
    header = " | ".join(STEPS)
    lines = [f"| model | N | eqs | eqs after alias | parse | flatten | {header} | structure total | status |",
             "|" + "---|" * (len(STEPS) + 8)]
    for r in sorted(records, key=lambda r: (MODELS.index(r["model"]), r["n"])):
        sec = r.get("seconds", {})
        lines.append(f"| {r['model']} | {r['n']} | {r.get('equations', '–')} | {r.get('equations_alias', '–')} | "
                     f"{_fmt(sec.get('parse'))} | {_fmt(sec.get('flatten'))} | "
                     + " | ".join(_fmt(sec.get(s)) for s in STEPS)
                     + f" | {_fmt(r.get('structure_s'))} | {r.get('status')} |")
    lines += ["", f"| model | decade | {header} | structure total (goal ≤ 1.1; steps ≤ 1.2) |",
              "|" + "---|" * (len(STEPS) + 3)]
    for row in rows:
        lines.append(f"| {row['model']} | {row['range']} | " + " | ".join(_fmt(row[s], 2) for s in STEPS)
                     + f" | {_fmt(row['structure'], 2)} (fit N≥100: {_fmt(row['structure_fit'], 2)}) |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-n", type=int, default=10000)
    parser.add_argument("--min-n", type=int, default=10)
    parser.add_argument("--case-timeout", type=float, default=300.0)
    parser.add_argument("--only", default="")
    parser.add_argument("--json", default="")
    parser.add_argument("--worker", nargs=3, metavar=("MODEL", "N", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(args.worker[0], int(args.worker[1]), args.worker[2])
        return 0
    models = [m for m in args.only.split(",") if m] or MODELS
    records = []
    for name in models:
        limit = args.max_n if name != "PendulumChain" else min(args.max_n, 10000)
        for n in (s for s in SIZES if args.min_n <= s <= limit):
            record = run_case(name, n, args.case_timeout)
            records.append(record)
            print(f"{name:14s} N={n:<7d} {record.get('status')}  {record['wall_s']:.1f} s", flush=True)
            if record.get("status") != "success":
                break  # a larger N would only take longer
    rows = slope_rows(records)
    print(markdown(records, rows))
    if args.json:
        Path(args.json).write_text(json.dumps({"records": records, "slopes": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
