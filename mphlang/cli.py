"""The `mph` command line (SPEC §3).

Exit status: 0 on success, 1 on model errors (printed located, no
traceback unless `--debug`) and failed simulations, 2 on usage errors.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from .lang.diagnostics import CompileError, printable


def printable_message(text: str) -> str:
    """A runtime message for the terminal: its lines kept, control characters from the model escaped."""
    return "\n".join(printable(line) for line in text.split("\n"))

# the compiler (sympy, scipy) is imported by the commands that need it, so `mph --help` is quick

EXAMPLES = """\
examples:
  mph check models/electrical/RLC.mph
  mph flatten models/electrical/RLC.mph --format json
  mph simulate models/electrical/RLC.mph --stop 0.01 -p r.R=20 -o out.csv
  mph plot out.csv c.v l.i --plot-file rlc.png
  mph linearize models/mechanical/DampedOscillator.mph
  mph compile models/electrical/RLC.mph -o build/rlc
  mph repl models/electrical/RLC.mph

exit status: 0 success, 1 model error or failed simulation, 2 usage error.
`mph COMMAND --help` describes each command.
"""

COMMAND_HELP = {
    "check": ("parse, flatten and analyse a model",
              "Print equation and variable counts, the states, the DAE index before reduction, the\n"
              "differentiated equations, the dummy derivatives, the BLT blocks and the initialization\n"
              "choices. Errors are printed as file:line:col: error[CODE]: message and exit with 1.",
              ["mph check models/electrical/RLC.mph",
               "mph check models/mechanical/CartesianPendulum.mph --format json"]),
    "flatten": ("print the flat model",
                "Print every scalar variable and equation of the model; each equation is tagged with\n"
                "the component and source line it came from.",
                ["mph flatten models/electrical/RLC.mph",
                 "mph flatten models/electrical/RLC.mph --format latex"]),
    "simulate": ("simulate and write the results",
                 "Simulate from --start to --stop (defaults from the model's experiment annotation) and\n"
                 "write the results (CSV by default, FILE.csv in the current folder). A failed run exits\n"
                 "with 1 and keeps the results computed up to the failure.",
                 ["mph simulate models/electrical/RLC.mph",
                  "mph simulate models/electrical/RLC.mph --stop 0.01 -p r.R=20 -o rlc.mat",
                  "mph simulate MODEL.mph --input u=1 --input load=table.csv  # CSV: time,value rows",
                  "mph simulate models/electrical/RLC.mph --plot c.v l.i --plot-file rlc.png"]),
    "plot": ("plot variables from a result file",
             "Plot variables of a CSV or MAT result against time: in a window when a display exists,\n"
             "else (or with --plot-file) to a PNG file (default RESULT.png).",
             ["mph plot RLC.csv c.v l.i --plot-file rlc.png"]),
    "linearize": ("A, B, C, D and eigenvalues about the state at T",
                  "Linearize der(x) = A x + B u, y = C x + D u about the state at time T (simulated to T\n"
                  "first when T is after the start). Inputs are the top-level `input`s, outputs the\n"
                  "top-level `output`s. Eigenvalues come with natural frequency and damping ratio.",
                  ["mph linearize models/mechanical/DampedOscillator.mph",
                   "mph linearize models/control/PILoop.mph --at 1.0"]),
    "compile": ("write the generated, standalone model code",
                "Write DIR/model.py (the generated residual and Jacobians), DIR/mphlang_runtime/ (the\n"
                "solvers, numpy and scipy only) and DIR/run.py, which simulates and writes result.csv.",
                ["mph compile models/electrical/RLC.mph -o build/rlc && python build/rlc/run.py"]),
    "sweep": ("a parameter study on one compile, in parallel",
              "Run the model once per parameter set (every combination of the -p values, the lists side by\n"
              "side with --design zip, or --samples N points of a Latin hypercube with --design lhs) and\n"
              "write one row per run: the parameters, the criteria, status and message (a failed run is\n"
              "recorded, never stops the study). Runs go to a local process pool (--workers, default every\n"
              "core) or a Dask cluster (--scheduler). FILE may be a study file (.toml/.json, its [sweep]).",
              ["mph sweep models/mechanical/DampedOscillator.mph -p springDamper.d=1:20:1 "
               "--criteria 'ise=integral(mass.s^2)' -o table.csv",
               "mph sweep models/electrical/RLC.mph -p r.R=5:50 -p c.C=50e-6:200e-6 --design lhs --samples 100 "
               "--criteria 'peak=max(c.v)' --criteria 'overshoot(c.v)' -o lhs.csv",
               "mph sweep study.toml --scheduler tcp://127.0.0.1:8786"]),
    "optimize": ("global search then local refinement over simulation criteria",
                 "Minimise the study's objective over the free parameters within their bounds: differential\n"
                 "evolution (its population evaluated in parallel) then Nelder-Mead from the best designs\n"
                 "(method de+nm), or L-BFGS-B with exact gradients from forward sensitivities (method\n"
                 "gradient). Constraints add penalties. Writes the history of every evaluation and a\n"
                 "convergence plot when the study asks for them.",
                 ["mph optimize study.toml", "mph optimize study.toml --scheduler tcp://127.0.0.1:8786"]),
    "repl": ("interactive shell",
             "Load a model, read its equations, ask why a variable is a state, change parameters and\n"
             "re-simulate without recompiling. Reads commands from a pipe too. Type `help` inside.",
             ["mph repl models/electrical/RLC.mph",
              "printf 'set r.R 20\\nsimulate\\nvalue c.v\\n' | mph repl models/electrical/RLC.mph"]),
}

DEFAULT_TIME_LIMIT = 600.0
"""Seconds `mph check` and `mph flatten` may take (a pathological file is stopped, located)."""
DEFAULT_MEMORY_LIMIT = 8192.0
"""Megabytes of address space `mph check` and `mph flatten` may use."""

COMPILE_STAGES = ("cache", "load", "parse", "flatten", "structure", "codegen")
"""Timings (seconds) that count as compilation in the summary line."""


class UsageError(Exception):
    """A command-line mistake (exit status 2)."""


class ProgressBar:
    """A one-line progress bar of simulated time on a terminal, shown once a run lasts over `delay` s.

    Called as bar(t) (the `progress` hook of `Model.simulate`); redraws at most every 0.1 s.
    """

    def __init__(self, t0: float, t1: float, stream=None, delay: float = 1.0, width: int = 30):
        self.t0, self.t1 = t0, t1
        self.stream = stream or sys.stderr
        self.width = width
        self.started = time.monotonic()
        self.delay = delay
        self.next_draw = self.started + delay
        self.drawn = False

    def __call__(self, t: float) -> None:
        now = time.monotonic()
        if now < self.next_draw:
            return
        self.next_draw = now + 0.1
        span = self.t1 - self.t0
        fraction = min(max((t - self.t0) / span, 0.0), 1.0) if span > 0 else 1.0
        filled = int(round(fraction * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        self.stream.write(f"\r[{bar}] {100 * fraction:5.1f}%  t = {t:<12.6g} {now - self.started:6.1f} s")
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        """Erase the bar (the summary line follows)."""
        if self.drawn:
            self.stream.write("\r" + " " * (self.width + 40) + "\r")
            self.stream.flush()


def _model(args):
    from .session import load

    if args.file is None and not args.model:
        raise UsageError("give a FILE, or a full class name with -m (found in --lib, MPHPATH, MODELICAPATH)")
    if args.file is not None and not Path(args.file).exists():
        raise UsageError(f"no such file: {args.file}")
    if args.file is not None and Path(args.file).is_dir() and not args.model:
        raise UsageError(f"{args.file} is a library folder: name the model with -m")
    return load(args.file, args.model, libs=args.lib)


def _cmd_check(args) -> int:
    from . import session  # noqa: F401 - the libraries are loaded before the memory is capped
    from .budget import budget

    with budget(args.time_limit, args.memory_limit, "mph check"):
        if args.format == "structure":
            print(_model(args).structured.pretty(), end="")
            return 0
        report = _model(args).check()
    if args.format == "json":
        import json

        print(json.dumps(report, indent=2))
    else:
        print(report)
    return 0


def _cmd_flatten(args) -> int:
    from . import session  # noqa: F401 - the libraries are loaded before the memory is capped
    from .budget import budget

    with budget(args.time_limit, args.memory_limit, "mph flatten"):
        flat = _model(args).flat
    if args.format == "json":
        print(flat.to_json())
    elif args.format == "latex":
        print(flat.to_latex())
    else:
        print(flat.pretty())
    return 0


def _parse_assignments(items, what: str) -> dict:
    values = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise UsageError(f"{what} must look like NAME=VALUE, got `{item}`")
        values[name.strip()] = value.strip()
    return values


def _number(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise UsageError(f"{what}: `{text}` is not a number") from None


def _input_table(name: str, path: str):
    """A (times, values) table from a CSV of two columns (a header line is allowed)."""
    import numpy as np

    try:
        with open(path) as handle:
            first = handle.readline()
        skip = 0 if _is_numeric_row(first) else 1
        table = np.loadtxt(path, delimiter=",", ndmin=2, comments="#", skiprows=skip)
    except ValueError as exc:
        raise UsageError(f"--input {name}: {path} is not a CSV of numbers: {exc}") from None
    if table.shape[0] < 1 or table.shape[1] != 2:
        raise UsageError(f"--input {name}: {path} must have two columns (time, value), "
                         f"it has {table.shape[1]}")
    if np.any(np.diff(table[:, 0]) < 0):
        raise UsageError(f"--input {name}: the times in {path} must not decrease")
    return table[:, 0], table[:, 1]


def _is_numeric_row(line: str) -> bool:
    try:
        [float(cell) for cell in line.split(",")]
    except ValueError:
        return False
    return True


def _inputs(items) -> dict:
    """--input NAME=VALUE or NAME=table.csv (two columns: time, value)."""
    inputs = {}
    for name, value in _parse_assignments(items, "--input").items():
        if value.lower().endswith(".csv") or Path(value).is_file():
            if not Path(value).is_file():
                raise UsageError(f"--input {name}: no such file: {value}")
            inputs[name] = _input_table(name, value)
        else:
            inputs[name] = _number(value, f"--input {name}")
    return inputs


def _check_output(out: str) -> None:
    """A result file ending with .csv or .mat, `-` (CSV on standard output), or an existing
    file that is not a regular one (`/dev/null`, a pipe): CSV is written there."""
    if out == "-" or _is_special_file(out):
        return
    if not out.endswith((".csv", ".mat")):
        raise UsageError(f"-o {out}: the result file must end with .csv or .mat (or be `-` for standard output)")
    if not Path(out).resolve().parent.is_dir():
        raise UsageError(f"-o {out}: no such folder: {Path(out).parent}")


def _is_special_file(out: str) -> bool:
    path = Path(out)
    return path.exists() and not path.is_file() and not path.is_dir()


def _write_result(result, out: str) -> None:
    """The result as CSV or MAT at `out`; `-` writes CSV to standard output."""
    if out == "-":
        result.to_csv(sys.stdout)
        sys.stdout.flush()
    elif out.endswith(".mat") and not _is_special_file(out):
        result.to_mat(out)
    else:
        result.to_csv(out)


def _cmd_simulate(args) -> int:
    params = {k: _number(v, f"-p {k}") for k, v in _parse_assignments(args.param, "-p").items()}
    inputs = _inputs(args.input)
    model = _model(args)
    out = args.output or f"{model.display_name}.csv"
    _check_output(out)
    bar = _progress_bar(model, args)
    try:
        result = model.simulate(args.start, args.stop, interval=args.interval, points=args.points,
                                solver=args.solver, rtol=args.rtol, atol=args.atol, params=params,
                                inputs=inputs, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    _write_result(result, out)
    print(summary_line(result, "standard output" if out == "-" else out), file=sys.stderr if out == "-" else sys.stdout)
    if result.status in ("failed", "interrupted"):
        print(printable_message(result.message), file=sys.stderr)
        return 1 if result.status == "failed" else 130
    if args.plot:
        _plot(result, args.plot, args.plot_file, default_file=f"{model.display_name}.png")
    return 0


def _progress_bar(model, args):
    if args.no_progress or not sys.stderr.isatty():
        return None
    experiment = model.system.experiment
    t0 = experiment.get("StartTime", 0.0) if args.start is None else args.start
    t1 = experiment.get("StopTime", 1.0) if args.stop is None else args.stop
    return ProgressBar(t0, t1)


def summary_line(result, out: str | None = None) -> str:
    """One line: status, time span, steps (rejected), events, compile and simulation seconds."""
    stats, timings = result.stats, result.timings
    compile_s = sum(timings.get(k, 0.0) for k in COMPILE_STAGES)
    events = stats.get("events", 0)
    text = (f"{result.status}: t = {result.t[0] if len(result.t) else 0:g} .. {result.t_reached:g}, "
            f"{stats.get('steps', 0)} steps ({stats.get('rejected', 0)} rejected), "
            f"{events} event{'s' if events != 1 else ''} ({stats.get('state_events', 0)} state, "
            f"{stats.get('time_events', 0)} time), "
            f"{stats.get('nfev', 0)} residual evaluations, compile {compile_s:.2f} s, "
            f"simulate {timings.get('simulate', 0.0):.2f} s")
    return text + (f" -> {out}" if out else "")


def _plot(result, names, plot_file, default_file: str):
    """Plot `names`: a window when a display exists and no file is asked for, else a PNG."""
    missing = [n for n in names if n not in result]
    if missing:
        import difflib

        hints = [difflib.get_close_matches(n, result.names, n=1) for n in missing]
        hint = "".join(f"; did you mean `{h[0]}`?" for h in hints if h)
        raise UsageError(f"no variable {', '.join(f'`{n}`' for n in missing)} in the result{hint}")
    target = plot_file or (None if has_display() else default_file)
    figure = result.plot(names, file=target)
    if target:
        print(f"plot written to {target}")
    else:
        import matplotlib.pyplot as plt

        plt.show()
    return figure


def read_result(path: str):
    """A result file (CSV with a `time` column, or a v4 MAT file) as a SimulationResult."""
    import numpy as np

    from .runtime.result import SimulationResult, read_mat

    params: dict[str, float] = {}
    try:
        if path.endswith(".mat"):
            columns = read_mat(path)
            t = np.asarray(columns.pop("time"), float)
            # parameters are stored at the two time bounds only (data_1)
            params = {n: float(v[0]) for n, v in columns.items() if len(v) != len(t)}
            names = [n for n in columns if n not in params]
            rows = np.array([columns[n] for n in names]).reshape(len(names), len(t))
        else:
            t, names, rows = _read_csv(path)
    except (ValueError, KeyError, OSError) as exc:
        raise UsageError(f"{path}: not a result file ({exc})") from None
    return SimulationResult(t=t, names=list(names) + list(params), trajectories=rows,
                            trajectory_names=list(names), param_names=list(params),
                            params=np.array(list(params.values()), float),
                            t_reached=float(t[-1]) if len(t) else 0.0)


def _read_csv(path: str):
    import csv

    import numpy as np

    with open(path, newline="") as handle:
        header = next(csv.reader(handle), [])
    if not header or header[0] != "time":
        raise ValueError("the first column must be `time`")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return table[:, 0], header[1:], table[:, 1:].T


def _cmd_plot(args) -> int:
    if not Path(args.result).is_file():
        raise UsageError(f"no such file: {args.result}")
    result = read_result(args.result)
    _plot(result, args.vars, args.plot_file, default_file=f"{Path(args.result).stem}.png")
    return 0


def has_display() -> bool:
    """A window can be opened: an X or Wayland display (and matplotlib not forced to a file backend)."""
    if os.environ.get("MPLBACKEND", "").lower() == "agg":
        return False
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _cmd_linearize(args) -> int:
    from .report import format_linearization

    for option in ("bode", "nyquist", "step"):
        target = getattr(args, option)
        if target is not None and not target.endswith(".png"):
            raise UsageError(f"--{option} {target}: the plot is written as PNG; the file must end with .png")
    lin = _model(args).linearize(t=args.at, outputs=args.output)
    print(format_linearization(lin))
    plots = [(option, getattr(args, option)) for option in ("bode", "nyquist", "step") if getattr(args, option)]
    if plots and (not lin.inputs or not lin.outputs):
        raise UsageError("a frequency response needs inputs (top-level `input`s) and outputs "
                         "(top-level `output`s or --output NAME)")
    for option, target in plots:
        getattr(lin, option)(file=target)
        print(f"{option} plot written to {target}")
    if lin.inputs and lin.outputs:
        zeros = lin.zeros()
        print(f"zeros ({lin.inputs[0]} -> {lin.outputs[0]}): "
              + (", ".join(f"{z.real:.6g}{z.imag:+.6g}j" if z.imag else f"{z.real:.6g}" for z in zeros) or "none"))
    return 0


def _cmd_compile(args) -> int:
    from .standalone import write_standalone

    if Path(args.output).exists() and not Path(args.output).is_dir():
        raise UsageError(f"-o {args.output}: exists and is not a folder")
    model = _model(args)
    path = write_standalone(model, Path(args.output))
    print(f"wrote {path}/model.py, {path}/mphlang_runtime/, {path}/run.py (python {path}/run.py [STOP])")
    return 0


def _sweep_request(args):
    """(model, values, criteria, options, simulate arguments, output) from a study file and the options."""
    from .study import load_study, sweep_values

    study = None
    if args.file.endswith((".toml", ".json")):
        study = load_study(args.file)
        model = study.load_model()
    else:
        model = _model(args)
    section = study.sweep if study else {}
    values = {name: sweep_values(name, spec) for name, spec in section.get("parameters", {}).items()}
    for item in args.param or []:
        name, sep, spec = item.partition("=")
        if not sep or not name.strip() or not spec.strip():
            raise UsageError(f"-p must look like NAME=LO:HI:STEP, NAME=A,B,C or NAME=LO:HI, got `{item}`")
        values[name.strip()] = sweep_values(name.strip(), spec.strip())
    if not values:
        raise UsageError("give the parameters to vary: -p NAME=LO:HI:STEP (or a study file with [sweep.parameters])")
    criteria = dict(study.criteria) if study else {}
    criteria.update(_criteria_options(args.criteria))
    simulate = study.simulate_args() if study else {"params": {}, "inputs": {}}
    simulate.update({k: v for k, v in (("start", args.start), ("stop", args.stop), ("interval", args.interval),
                                        ("points", args.points), ("solver", args.solver), ("rtol", args.rtol),
                                        ("atol", args.atol)) if v is not None})
    simulate["params"].update({k: _number(v, f"--set {k}") for k, v in _parse_assignments(args.set, "--set").items()})
    simulate["inputs"].update(_inputs(args.input))
    options = {"design": args.design or section.get("design", "grid"),
               "samples": args.samples if args.samples is not None else section.get("samples"),
               "seed": args.seed if args.seed is not None else section.get("seed"),
               "workers": args.workers if args.workers is not None else section.get("workers")}
    output = args.output or (str(study.file(section["output"])) if study and "output" in section else None)
    return model, values, criteria, options, simulate, output or f"{Path(args.file).stem}_sweep.csv"


def _criteria_options(items) -> dict:
    """--criteria NAME=EXPR or EXPR (named by its text)."""
    named = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        if sep and name.strip().isidentifier():
            named[name.strip()] = text.strip()
        else:
            named[item.strip()] = item.strip()
    return named


def _cmd_sweep(args) -> int:
    from .analyses import ProgressText

    model, values, criteria, options, simulate, output = _sweep_request(args)
    if not output.endswith(".csv"):
        raise UsageError(f"-o {output}: the table is written as CSV; the file must end with .csv")
    if not Path(output).resolve().parent.is_dir():
        raise UsageError(f"-o {output}: no such folder: {Path(output).parent}")
    bar = None if args.no_progress or not sys.stderr.isatty() else ProgressText()
    started = time.perf_counter()
    try:
        table = model.sweep(values, criteria, progress=bar, scheduler=args.scheduler, **options, **simulate)
    finally:
        if bar is not None:
            bar.close()
    table.to_csv(output, index=False)
    failed = table[table["status"] == "failed"]
    where = "a Dask cluster" if args.scheduler else f"{options['workers'] or 'every'} worker(s)"
    print(f"sweep: {len(table)} runs ({len(failed)} failed) on {where}, "
          f"{time.perf_counter() - started:.2f} s -> {output}")
    for _, row in failed.head(3).iterrows():
        print(f"  failed: {row['message']}", file=sys.stderr)
    return 1 if len(table) and len(failed) == len(table) else 0


def _cmd_optimize(args) -> int:
    from .study import load_study

    study = load_study(args.file)
    section = study.optimize
    if "objective" not in section or "parameters" not in section:
        raise UsageError(f"{args.file}: [optimize] needs `objective` and [optimize.parameters] (name = [lo, hi])")
    model = study.load_model()
    options = dict(section.get("options", {}))
    history, plot = study.file(options.pop("history", None)), study.file(options.pop("plot", None))
    workers = args.workers if args.workers is not None else options.pop("workers", None)
    options.pop("workers", None)
    simulate = study.simulate_args()
    simulate.update({k: v for k, v in (("start", args.start), ("stop", args.stop), ("interval", args.interval),
                                        ("points", args.points), ("solver", args.solver), ("rtol", args.rtol),
                                        ("atol", args.atol)) if v is not None})
    simulate["fixed"] = simulate.pop("params")
    result = model.optimize(section["objective"], section["parameters"], method=args.method or section.get(
        "method", "de+nm"), constraints=section.get("constraints"), criteria=study.criteria,
        seed=args.seed if args.seed is not None else section.get("seed"), options=options, workers=workers,
        scheduler=args.scheduler, progress=not args.no_progress, history=history, plot=plot, **simulate)
    values = ", ".join(f"{name} = {value:.8g}" for name, value in result.x.items())
    print(f"optimum: {values}; objective {result.fun:.8g} ({result.method}, {result.nfev} simulations, "
          f"{result.seconds:.1f} s)")
    for name, value in result.criteria.items():
        if name not in ("status", "message", "seconds", "objective") and not name.startswith("constraint"):
            print(f"  {name} = {value:.8g}")
    print(f"  {result.message}")
    for label, path in (("history", history), ("convergence plot", plot)):
        if path is not None:
            print(f"  {label} -> {path}")
    return 0 if result.success else 1


def _cmd_repl(args) -> int:
    from .repl import run_repl

    if args.file and not Path(args.file).is_file():
        raise UsageError(f"no such file: {args.file}")
    return run_repl(args.file, libs=args.lib, model=args.model, echo=args.echo)


def _add_model_args(sub) -> None:
    sub.add_argument("file", metavar="FILE", nargs="?",
                     help="a .mph or .mo file, or a library folder (with package.mo); "
                          "optional when -m gives a full name")
    sub.add_argument("-m", "--model", default=None, metavar="NAME",
                     help="class to use, e.g. Pkg.Model or Lib.Examples.Test "
                          "(default: the only non-partial model in FILE)")
    sub.add_argument("--lib", action="append", default=[], metavar="DIR",
                     help="an extra library root (repeatable), searched before FILE's folder, MPHPATH, "
                          "MODELICAPATH and library/")
    sub.add_argument("--max-elements", type=_count, default=None, metavar="N",
                     help="largest number of scalar elements of one array, range or model "
                          "(default 1,000,000 or $MPH_MAX_ELEMENTS)")


def _count(text: str) -> int:
    """A positive count for argparse: `100000` or `1e5`."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"`{text}` is not a number") from None
    if not (value >= 1 and value.is_integer()):
        raise argparse.ArgumentTypeError(f"`{text}` is not a positive whole number")
    return int(value)


def _add_budget_args(sub) -> None:
    sub.add_argument("--time-limit", type=float, default=DEFAULT_TIME_LIMIT, metavar="S",
                     help=f"stop after S seconds (default {DEFAULT_TIME_LIMIT:g}; 0: no limit)")
    sub.add_argument("--memory-limit", type=float, default=DEFAULT_MEMORY_LIMIT, metavar="MB",
                     help=f"use at most MB more megabytes than at the start (default {DEFAULT_MEMORY_LIMIT:g}; 0: no limit)")


def _command(commands, name: str, common):
    summary, description, examples = COMMAND_HELP[name]
    epilog = "examples:\n" + "\n".join(f"  {line}" for line in examples)
    return commands.add_parser(name, help=summary, description=f"{summary}.\n\n{description}",
                               epilog=epilog, parents=[common],
                               formatter_class=argparse.RawDescriptionHelpFormatter)


def _add_simulate(commands, common) -> None:
    simulate = _command(commands, "simulate", common)
    _add_model_args(simulate)
    simulate.add_argument("--start", type=float, default=None, metavar="T0", help="start time")
    simulate.add_argument("--stop", type=float, default=None, metavar="T", help="stop time")
    grid = simulate.add_mutually_exclusive_group()
    grid.add_argument("--interval", type=float, default=None, metavar="DT", help="output interval")
    grid.add_argument("--points", type=int, default=None, metavar="N", help="number of output points")
    simulate.add_argument("--solver", choices=["bdf", "radau"], default="bdf",
                          help="variable-order BDF (default) or Radau IIA order 5")
    simulate.add_argument("--rtol", type=float, default=None, metavar="R",
                          help="relative tolerance (default: the experiment's Tolerance, else 1e-6)")
    simulate.add_argument("--atol", type=float, default=None, metavar="A",
                          help="absolute tolerance (default: rtol/100)")
    simulate.add_argument("-p", "--param", action="append", metavar="NAME=VALUE",
                          help="set a parameter (repeatable); no recompilation")
    simulate.add_argument("--input", action="append", metavar="NAME=VALUE|CSV",
                          help="drive a top-level input: a constant, or a CSV of (time, value) rows")
    simulate.add_argument("-o", "--output", default=None, metavar="OUT.csv|OUT.mat",
                          help="result file (default: FILE's name with .csv); .mat is the Dymola v4 layout")
    simulate.add_argument("--plot", nargs="+", metavar="VAR", help="plot these variables after the run")
    simulate.add_argument("--plot-file", default=None, metavar="PNG",
                          help="write the plot here (default without a display: FILE's name with .png)")
    simulate.add_argument("--no-progress", action="store_true", help="no progress bar on the terminal")
    simulate.set_defaults(run=_cmd_simulate)


def _add_run_options(sub) -> None:
    """The simulation settings of sweep and optimize (defaults: the study, then the experiment)."""
    sub.add_argument("--start", type=float, default=None, metavar="T0", help="start time")
    sub.add_argument("--stop", type=float, default=None, metavar="T", help="stop time")
    grid = sub.add_mutually_exclusive_group()
    grid.add_argument("--interval", type=float, default=None, metavar="DT", help="output interval")
    grid.add_argument("--points", type=int, default=None, metavar="N", help="number of output points")
    sub.add_argument("--solver", choices=["bdf", "radau"], default=None, help="bdf (default) or radau")
    sub.add_argument("--rtol", type=float, default=None, metavar="R", help="relative tolerance")
    sub.add_argument("--atol", type=float, default=None, metavar="A", help="absolute tolerance")
    sub.add_argument("--scheduler", default=None, metavar="ADDR",
                     help="a Dask scheduler address (tcp://host:8786); default: a local process pool")
    sub.add_argument("--no-progress", action="store_true", help="no progress bar on the terminal")


def _add_sweep(commands, common) -> None:
    sweep = _command(commands, "sweep", common)
    _add_model_args(sweep)
    sweep.add_argument("-p", "--param", action="append", metavar="NAME=SPEC",
                       help="a parameter to vary: LO:HI:STEP, A,B,C, or LO:HI (bounds for --design lhs)")
    sweep.add_argument("--criteria", action="append", metavar="[NAME=]EXPR",
                       help="a criterion per run, e.g. 'peak=max(c.v)' (repeatable; vocabulary in the README)")
    sweep.add_argument("--design", choices=["grid", "zip", "lhs"], default=None,
                       help="grid: every combination (default); zip: the lists side by side; lhs: Latin hypercube")
    sweep.add_argument("--samples", type=int, default=None, metavar="N", help="runs of a Latin hypercube")
    sweep.add_argument("--seed", type=int, default=None, metavar="S", help="seed of the Latin hypercube")
    sweep.add_argument("--workers", type=int, default=None, metavar="N",
                       help="local processes (default: every core; 1 runs in this process)")
    sweep.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed parameter value of every run")
    sweep.add_argument("--input", action="append", metavar="NAME=VALUE|CSV", help="drive a top-level input")
    sweep.add_argument("-o", "--output", default=None, metavar="TABLE.csv",
                       help="the table (default: FILE's name with _sweep.csv)")
    _add_run_options(sweep)
    sweep.set_defaults(run=_cmd_sweep)


def _add_optimize(commands, common) -> None:
    optimize = _command(commands, "optimize", common)
    optimize.add_argument("file", metavar="STUDY", help="the study file (.toml or .json; format in the README)")
    optimize.add_argument("--method", choices=["de+nm", "gradient"], default=None,
                          help="override the study's method")
    optimize.add_argument("--seed", type=int, default=None, metavar="S", help="override the study's seed")
    optimize.add_argument("--workers", type=int, default=None, metavar="N",
                          help="local processes for the population (default: every core)")
    _add_run_options(optimize)
    optimize.set_defaults(run=_cmd_optimize)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every `mph` command."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show Python tracebacks")
    parser = argparse.ArgumentParser(prog="mph", description="Compile, simulate and analyse .mph models.",
                                     epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true", help="show Python tracebacks")
    parser.add_argument("--version", action="version", version=f"mph {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    check = _command(commands, "check", common)
    _add_model_args(check)
    check.add_argument("--format", choices=["text", "json", "structure"], default="text",
                       help="text (default), JSON (schema in the README), or every decision of the "
                            "structure stage (states, dummy derivatives, state-selection groups, BLT blocks)")
    _add_budget_args(check)
    check.set_defaults(run=_cmd_check)

    flatten = _command(commands, "flatten", common)
    _add_model_args(flatten)
    flatten.add_argument("--format", choices=["text", "json", "latex"], default="text",
                         help="Modelica-like text (default), JSON (schema in the README) or LaTeX")
    _add_budget_args(flatten)
    flatten.set_defaults(run=_cmd_flatten)

    _add_simulate(commands, common)

    plot = _command(commands, "plot", common)
    plot.add_argument("result", metavar="RESULT", help="a .csv or .mat file written by `mph simulate`")
    plot.add_argument("vars", nargs="+", metavar="VAR", help="variables to plot")
    plot.add_argument("--plot-file", default=None, metavar="PNG", help="write the plot to this PNG")
    plot.set_defaults(run=_cmd_plot)

    linearize = _command(commands, "linearize", common)
    _add_model_args(linearize)
    linearize.add_argument("--at", type=float, default=0.0, metavar="T", help="time of the operating point")
    linearize.add_argument("--output", action="append", default=None, metavar="NAME",
                           help="a variable as an output (repeatable; default: the top-level outputs)")
    linearize.add_argument("--bode", default=None, metavar="OUT.png", help="write the Bode plot (first channel)")
    linearize.add_argument("--nyquist", default=None, metavar="OUT.png", help="write the Nyquist plot")
    linearize.add_argument("--step", default=None, metavar="OUT.png", help="write the step response")
    linearize.set_defaults(run=_cmd_linearize)

    compile_ = _command(commands, "compile", common)
    _add_model_args(compile_)
    compile_.add_argument("-o", "--output", required=True, metavar="DIR", help="folder to write")
    compile_.set_defaults(run=_cmd_compile)

    _add_sweep(commands, common)
    _add_optimize(commands, common)

    repl = _command(commands, "repl", common)
    _add_model_args(repl)
    repl.add_argument("--echo", action="store_true", help="from a pipe: print each command after `mph> `")
    repl.set_defaults(run=_cmd_repl)
    return parser


def _version() -> str:
    from . import __version__

    return __version__


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `mph` console script: exit 0 success, 1 model error, 2 usage error."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "max_elements", None):
        from .lang import limits

        limits.configure(elements=args.max_elements)
    try:
        return args.run(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as err:
        if args.debug:
            raise
        status, text = _failure(err, args.command)
        print(text, file=sys.stderr)
        return status


def _failure(err: Exception, command: str) -> tuple[int, str]:
    """(exit status, message) for an exception that ends a command."""
    from .lang.diagnostics import printable
    from .session import ModelUsageError

    if isinstance(err, CompileError):
        return 1, str(err)
    if isinstance(err, (UsageError, ModelUsageError)):
        return 2, f"mph {command}: error: {printable(str(err))}"
    from .budget import BudgetExceeded
    from .internal import internal_error_message, located_message

    if isinstance(err, BudgetExceeded):
        return 1, located_message(f"mph {command}: error: {err}", err)
    if isinstance(err, MemoryError):
        return 1, located_message(f"mph {command}: error: out of memory (the memory limit; --memory-limit "
                                  "raises it, --max-elements lowers the largest array)", err)

    # a bug of ours: said so, with the place in the model; the traceback with --debug
    return 1, internal_error_message(err, command)


if __name__ == "__main__":
    sys.exit(main())
