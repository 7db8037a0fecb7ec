"""Markdown tables and the log-log plot of a run.py report (the dict it writes as JSON)."""

from __future__ import annotations

from measure import ALL_STAGES, COMPILE_STAGES

STAGE_SHORT = {"grammar": "gram", "parse": "parse", "flatten": "flat", "discrete": "discr", "alias": "alias",
               "graph": "graph", "regularity": "reg", "references": "refs", "pantelides": "pant",
               "differentiate": "diff", "start_point": "start", "dummy_derivatives": "dummy", "state_sets": "sets",
               "matching": "match",
               "blt": "blt", "tearing": "tear", "init_analysis": "initA", "codegen": "cgen", "build": "build",
               "initialization": "init", "simulation": "sim"}


def _num(value, digits=3) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _compile(record, key="stages") -> float | None:
    stages = record.get(key, {})
    if any(stages.get(s) is None for s in COMPILE_STAGES):
        return None
    return sum(stages[s] for s in COMPILE_STAGES)


def _by(records, kind):
    return {(r["model"], r["n"]): r for r in records if r["kind"] == kind}


def overview_table(report) -> list[str]:
    lines = ["| model | N | eqs flat | eqs after alias | system n | index | compile s | compile CPU s | init s | "
             "sim s | steps | nfev | njev | nlu | peak MB | status |", "|" + "---|" * 16]
    for r in sorted(_by(report["records"], "ours").values(), key=lambda r: (r["model"], r["n"])):
        st, stats = r.get("stages", {}), r.get("solver_stats", {})
        lines.append(f"| {r['model']} | {r['n']} | {_num(r.get('equations_flat'))} | {_num(r.get('equations_alias'))} | "
                     f"{_num(r.get('n_system'))} | {_num(r.get('index'))} | {_num(_compile(r))} | {_num(_compile(r, 'cpu'))} | "
                     f"{_num(st.get('initialization'))} | {_num(st.get('simulation'))} | {_num(stats.get('steps'))} | "
                     f"{_num(stats.get('nfev'))} | {_num(stats.get('njev'))} | {_num(stats.get('nlu'))} | "
                     f"{_num(r.get('peak_mb_total') or max(r.get('peak_mb', {}).values(), default=None))} | "
                     f"{_status(r)} |")
    return lines


def _status(record) -> str:
    status = record.get("status", "?")
    message = record.get("message") or record.get("reason") or ""
    return f"{status}: {message[:90]}" if status not in ("success",) and message else status


def stage_table(report) -> list[str]:
    header = " | ".join(STAGE_SHORT[s] for s in ALL_STAGES)
    lines = [f"| model | N | {header} |", "|" + "---|" * (len(ALL_STAGES) + 2)]
    for r in sorted(_by(report["records"], "ours").values(), key=lambda r: (r["model"], r["n"])):
        st = r.get("stages", {})
        if not st:
            continue
        lines.append(f"| {r['model']} | {r['n']} | " + " | ".join(_num(st.get(s), 2) for s in ALL_STAGES) + " |")
    return lines


def slope_table(report) -> list[str]:
    header = " | ".join(STAGE_SHORT[s] for s in ALL_STAGES)
    lines = [f"| model | decade | compile | compile fit N≥100 | memory | {header} |",
             "|" + "---|" * (len(ALL_STAGES) + 5)]
    for name, entry in sorted(report["slopes"].items()):
        lines.append(f"| {name} | {entry['range']} | {_num(entry['compile'], 2)} | "
                     f"{_num(entry['compile_fit_from_100'], 2)} | {_num(entry['memory'], 2)} | "
                     + " | ".join(_num(entry.get(s), 2) for s in ALL_STAGES) + " |")
    return lines


def baseline_table(report) -> list[str]:
    ours, scipy = _by(report["records"], "ours"), _by(report["records"], "scipy")
    lines = ["| model | N | ours BDF sim s | scipy BDF s | scipy Radau s | ours/scipy BDF | ours residual µs "
             "(n) | numpy residual µs (n) | residual ratio | final value ours / scipy Radau |", "|" + "---|" * 10]
    for key in sorted(scipy):
        s, o = scipy[key], ours.get(key, {})
        bdf, radau = s.get("methods", {}).get("BDF", {}), s.get("methods", {}).get("Radau", {})
        sim = o.get("stages", {}).get("simulation") if o.get("status") == "success" else None
        ratio = sim / bdf["seconds"] if sim and bdf.get("seconds") else None
        res, hand = o.get("residual_s"), o.get("hand_residual_s")
        rr = res / hand if res and hand else None
        ours_final = next(iter((o.get("final") or {}).values()), None)
        ref = next(iter(radau.get("final", {}).values()), None)
        lines.append(f"| {key[0]} | {key[1]} | {_num(sim)} | {_num(bdf.get('seconds'))} | "
                     f"{_num(radau.get('seconds'))} | {_num(ratio, 2)} | "
                     f"{_num(res * 1e6 if res else None)} ({_num(o.get('n_system'))}) | "
                     f"{_num(hand * 1e6 if hand else None)} ({_num(o.get('hand_n'))}) | {_num(rr, 2)} | "
                     f"{_num(ours_final, 6)} / {_num(ref, 6)} |")
    return lines


def peer_table(report) -> list[str]:
    ours = _by(report["records"], "ours")
    lines = ["| model | N | peer | compile s | simulate s | ours compile s | ours sim s | final value peer / ours | "
             "status |", "|" + "---|" * 9]
    peers = [r for r in report["records"] if r["kind"] not in ("ours", "scipy")]
    for r in sorted(peers, key=lambda r: (r["model"], r["n"], r["kind"])):
        o = ours.get((r["model"], r["n"]), {})
        peer_final = next(iter((r.get("final") or {}).values()), None)
        ours_final = next(iter((o.get("final") or {}).values()), None)
        lines.append(f"| {r['model']} | {r['n']} | {r['kind']} | {_num(r.get('compile_s'))} | "
                     f"{_num(r.get('simulate_s'))} | {_num(_compile(o))} | {_num(o.get('stages', {}).get('simulation'))} | "
                     f"{_num(peer_final, 6)} / {_num(ours_final, 6)} | {_status(r)} |")
    return lines


def goals(report) -> list[str]:
    """The issue-9 goals read off this run."""
    ours = _by(report["records"], "ours")
    lines = []
    first_step = [r["stages"].get("initialization", 0) + _compile(r) for (m, n), r in ours.items()
                  if n == 10 and _compile(r) is not None]
    first_cpu = [_compile(r, "cpu") for (m, n), r in ours.items() if n == 10 and _compile(r, "cpu") is not None]
    if first_step:
        lines.append(f"- N = 10, text to first solver step (compile + initialization): "
                     f"{min(first_step):.2f}–{max(first_step):.2f} s wall, compile CPU "
                     f"{min(first_cpu):.2f}–{max(first_cpu):.2f} s (goal ≤ 0.3 s)")
    largest = {}
    for (m, n), r in ours.items():
        if _compile(r, "cpu") is not None and n > largest.get(m, (0, 0))[0]:
            largest[m] = (n, _compile(r, "cpu"))
    lines.append("- largest N compiled within the case limit (compile CPU s): "
                 + ", ".join(f"{m} N={n} {c:.2f} s" for m, (n, c) in sorted(largest.items())))
    big = {m: _compile(r) for (m, n), r in ours.items() if n == 10000}
    done = {m: c for m, c in big.items() if c is not None}
    if big:
        lines.append(f"- N = 10,000 compile: {len(done)} of {len(big)} models finished within the case limit"
                     + (": " + ", ".join(f"{m} {c:.1f} s" for m, c in sorted(done.items())) if done else "")
                     + " (goal ≤ 20 s)")
    line_pairs = [(n, _compile(ours[("TransmissionLineComponents", n)]), _compile(ours[("TransmissionLineEquations", n)]))
                  for (m, n) in ours if m == "TransmissionLineComponents" and ("TransmissionLineEquations", n) in ours]
    ratios = [f"N={n}: {c / r:.2f}x" for n, c, r in sorted(line_pairs) if c and r]
    line_pairs = [(n, _compile(ours[("TransmissionLineComponents", n)], "cpu"),
                   _compile(ours[("TransmissionLineEquations", n)], "cpu"))
                  for (m, n) in ours if m == "TransmissionLineComponents" and ("TransmissionLineEquations", n) in ours]
    ratios += [f"N={n}: {c / r:.2f}x CPU" for n, c, r in sorted(line_pairs) if c and r]
    if ratios:
        lines.append("- component-based / raw-equation transmission line compile time: " + ", ".join(ratios)
                     + " (goal ≤ 2x)")
    return lines


def markdown(report) -> str:
    machine = report["machine"]
    settings = report["settings"]
    horizons = ", ".join(f"{m} 0–{c['stop']:g} s rtol {c['rtol']:g}" for m, c in settings["models"].items())
    parts = [
        f"Run {machine['date_utc']} on {machine['platform']} ({machine['cpus']} CPUs), Python {machine['python']}; "
        f"load average {machine.get('load_average_before', ['?'])[0]} before, {machine['load_average'][0]} after "
        "(other work on the machine inflates wall times; CPU seconds are less affected); "
        f"suite {report['suite_seconds']:.0f} s with {settings.get('jobs', 1)} cases at once; per-case limit "
        f"{settings['case_timeout_s']:.0f} s (baselines and peers {settings.get('baseline_timeout_s', 0):.0f} s).",
        f"Horizons and tolerances (atol {settings['atol']:g} for all, ours BDF): {horizons}. "
        f"Memory: {settings['memory']}. Peers: {', '.join(settings['peers']) or 'none installed'}.",
        "", "### Goals", *goals(report),
        "", "### Sizes, compile and simulation", *overview_table(report),
        "", "### Seconds per stage", *stage_table(report),
        "", "### Log-log slopes over the last decade measured (compile stages: CPU seconds)", *slope_table(report),
        "", "### Baselines: scipy solve_ivp on the hand-coded ODE (jac_sparsity), hand-vectorised numpy residual",
        *baseline_table(report),
        "", "### Peers on the raw-equation models", *peer_table(report), ""]
    return "\n".join(parts)


def plot(report, path: str) -> None:
    """Log-log plot: compile CPU seconds and simulation wall seconds against N, one line per model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ours = [r for r in report["records"] if r["kind"] == "ours" and r.get("stages")]
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for name in sorted({r["model"] for r in ours}):
        rows = sorted((r for r in ours if r["model"] == name), key=lambda r: r["n"])
        comp = [(r["n"], _compile(r, "cpu")) for r in rows if _compile(r, "cpu")]
        sim = [(r["n"], r["stages"].get("simulation")) for r in rows if r["stages"].get("simulation")]
        if comp:
            axes[0].loglog(*zip(*comp), marker="o", label=name)
        if sim:
            axes[1].loglog(*zip(*sim), marker="o", label=name)
    for ax, title in zip(axes, ("compile, grammar .. build (CPU seconds)", "simulation, BDF (wall seconds)")):
        ax.set_xlabel("N")
        ax.set_ylabel("seconds")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    ns = sorted({r["n"] for r in ours})
    if ns:
        axes[0].loglog(ns, [1e-3 * n for n in ns], "k--", lw=0.8, label="slope 1")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
