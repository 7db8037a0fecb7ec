"""`mph repl`: load a model, read its equations, change parameters, re-simulate.

Built on `cmd.Cmd`, which gives readline history and tab completion on a
terminal and reads commands line by line from a pipe, so sessions can be
scripted. Errors are printed and the session goes on; from a pipe, the exit
status is 1 when a command failed.
"""

from __future__ import annotations

import cmd
import fnmatch
import glob
import os
import sys
from pathlib import Path

from .lang.diagnostics import CompileError

HISTORY_FILE = Path(os.environ.get("MPH_HISTORY", Path.home() / ".mph_history"))
HISTORY_LENGTH = 1000


class Repl(cmd.Cmd):
    """The interactive shell; one `do_X` method per command."""

    intro = "mphlang REPL. Type `help` for commands, `quit` to leave."
    prompt = "mph> "

    def __init__(self, libs=None, stdin=None, stdout=None, echo: bool = False):
        super().__init__(stdin=stdin, stdout=stdout)
        self.libs = libs or []
        self.model = None
        self.params: dict[str, float] = {}
        self.result = None
        self.failed = False
        self.echo = echo
        if stdin is not None and not stdin.isatty():
            self.use_rawinput = False
            self.prompt = ""
            self.intro = None

    # ------------------------------------------------------------ plumbing

    def say(self, text: str = "") -> None:
        self.stdout.write(text + "\n")

    def precmd(self, line: str) -> str:
        if self.echo and line.strip() and line != "EOF":
            self.say(f"mph> {line.rstrip()}")
        return line

    def onecmd(self, line: str) -> bool:
        try:
            return super().onecmd(line)
        except CompileError as err:
            self.say(str(err))
        except (ValueError, KeyError, OSError) as err:
            self.say(f"error: {str(err).strip(chr(39))}")
        except Exception as err:  # a bug of ours: said so, and the session stays alive
            from .internal import internal_error_message

            self.say(internal_error_message(err, "repl"))
        self.failed = True
        return False

    def emptyline(self) -> bool:
        return False

    def default(self, line: str) -> None:
        if line.lstrip().startswith("#"):  # comments in scripts
            return
        raise ValueError(f"unknown command `{line.split()[0]}`; type `help`")

    def _need_model(self):
        if self.model is None:
            raise ValueError("no model loaded; use `load FILE [MODEL]`")
        return self.model

    def _need_result(self):
        if self.result is None:
            raise ValueError("no simulation yet; use `simulate [STOP]`")
        return self.result

    def _names(self) -> list[str]:
        return list(self.model.flat.variables) if self.model is not None else []

    def _complete_names(self, text, *_):
        return [n for n in self._names() if n.startswith(text)]

    # ------------------------------------------------------------ commands

    def do_load(self, arg: str) -> None:
        """load FILE [MODEL] -- open a model file (MODEL: the class to use)"""
        from .session import load

        parts = arg.split()
        if not parts or len(parts) > 2:
            raise ValueError("usage: load FILE [MODEL]")
        if not Path(parts[0]).is_file():
            raise ValueError(f"no such file: {parts[0]}")
        model = load(parts[0], parts[1] if len(parts) > 1 else None, libs=self.libs)
        flat = model.flat
        self.model, self.params, self.result = model, {}, None
        self.say(f"loaded {flat.name}: {len(flat.equations)} equations, {len(flat.unknowns())} unknowns, "
                 f"{len(flat.parameters())} parameters")

    def do_flat(self, arg: str) -> None:
        """flat -- print the flat model (as `mph flatten`)"""
        self.say(self._need_model().flat.pretty())

    def do_vars(self, arg: str) -> None:
        """vars [GLOB] -- list variables matching GLOB (kind, unit, start or value, description)"""
        flat = self._need_model().flat
        pattern = arg.strip() or "*"
        rows = [(v.name, v.variability.value + (f" {v.causality}" if v.causality else ""), v.unit or "",
                 _value_text(v), v.description or "")
                for v in flat.variables.values() if fnmatch.fnmatchcase(v.name, pattern)]
        if not rows:
            raise ValueError(f"no variable matches `{pattern}`")
        self._table(["name", "kind", "unit", "value/start", "description"], rows)

    def do_eqs(self, arg: str) -> None:
        """eqs [GLOB] -- equations that mention variables matching GLOB, with their origin"""
        flat = self._need_model().flat
        pattern = arg.strip() or "*"
        shown = 0
        for eq in flat.equations:
            names = sorted(s.name for s in eq.residual.free_symbols)
            if any(fnmatch.fnmatchcase(n, pattern) or fnmatch.fnmatchcase(n, f"der({pattern})") for n in names):
                self.say(_equation_line(eq).strip())
                shown += 1
        if not shown:
            raise ValueError(f"no equation mentions `{pattern}`")

    def do_show(self, arg: str) -> None:
        """show NAME -- attributes, origin, equations and BLT block of a variable"""
        from .report import explain

        model = self._need_model()
        name = arg.strip()
        if not name:
            raise ValueError("usage: show NAME")
        if name not in model.flat.variables:
            raise ValueError(explain(model.flat, model.structured, name))
        self.say(explain(model.flat, model.structured, name))
        variable = model.flat.variables[name]
        if variable.start is not None:
            self.say(f"  start = {variable.start}" + (" (fixed)" if variable.fixed else ""))
        mentions = [eq for eq in model.flat.equations
                    if any(s.name in (name, f"der({name})") for s in eq.residual.free_symbols)]
        if mentions:
            self.say(f"  appears in {len(mentions)} equation{'s' if len(mentions) != 1 else ''}:")
            for eq in mentions:
                self.say(f"    {_equation_line(eq).strip()}")

    def do_structure(self, arg: str) -> None:
        """structure -- index, states, dummy derivatives, BLT summary, initialization"""
        self.say(str(self._need_model().check()))

    def do_set(self, arg: str) -> None:
        """set NAME VALUE -- change a parameter for the next simulation (no recompilation unless it sets sizes)"""
        parts = arg.replace("=", " ").split()
        if len(parts) != 2:
            raise ValueError("usage: set NAME VALUE")
        model = self._need_model()
        name = parts[0]
        if name not in model.system.param_names:
            import difflib

            close = difflib.get_close_matches(name, model.system.param_names, n=3)
            hint = f"; did you mean {', '.join(f'`{c}`' for c in close)}?" if close else ""
            raise ValueError(f"`{name}` is not a parameter{hint}")
        try:
            value = float(parts[1])
        except ValueError:
            raise ValueError(f"`{parts[1]}` is not a number") from None
        from .session import check_parameters

        check_parameters(model.system, {name: value})  # structural and bound parameters are refused here
        self.params[name] = value
        structural = name in model.structural_parameters()
        self.say(f"{name} = {value:g}" + (" (it shapes the model: the next simulate compiles it again)"
                                          if structural else ""))

    def do_simulate(self, arg: str) -> None:
        """simulate [STOP] -- simulate with the parameters set so far (compiled code is reused)"""
        from .cli import summary_line

        model = self._need_model()
        try:
            stop = float(arg) if arg.strip() else None
        except ValueError:
            raise ValueError(f"usage: simulate [STOP]; `{arg.strip()}` is not a number") from None
        bar = None
        if self.use_rawinput and sys.stderr.isatty():  # a progress bar for long runs on a terminal
            from .cli import ProgressBar

            start = model.system.experiment.get("StartTime", 0.0)
            bar = ProgressBar(start, model.system.experiment.get("StopTime", 1.0) if stop is None else stop)
        try:
            self.result = model.simulate(stop=stop, params=dict(self.params), progress=bar)
        finally:
            if bar is not None:
                bar.close()
        self.say(summary_line(self.result))
        if self.result.status == "failed":
            self.say(self.result.message)
            self.failed = True

    def do_value(self, arg: str) -> None:
        """value VAR [T] -- value of VAR at time T (default: the end) of the last simulation"""
        import numpy as np

        result = self._need_result()
        parts = arg.split()
        if not parts or len(parts) > 2:
            raise ValueError("usage: value VAR [T]")
        if parts[0] not in result:
            raise ValueError(f"no variable `{parts[0]}` in the result")
        t = float(parts[1]) if len(parts) > 1 else float(result.t[-1])
        if not result.t[0] <= t <= result.t[-1]:
            raise ValueError(f"t = {t:g} is outside the simulated interval {result.t[0]:g} .. {result.t[-1]:g}")
        self.say(f"{parts[0]}({t:g}) = {float(np.interp(t, result.t, result[parts[0]])):.10g}")

    def do_plot(self, arg: str) -> None:
        """plot VAR... -- plot variables of the last simulation (to mph_plot.png without a display)"""
        from .cli import has_display

        result = self._need_result()
        names = arg.split()
        if not names:
            raise ValueError("usage: plot VAR...")
        missing = [n for n in names if n not in result]
        if missing:
            raise ValueError(f"no variable {', '.join(f'`{n}`' for n in missing)} in the result")
        target = None if has_display() else "mph_plot.png"
        result.plot(names, file=target)
        if target is None:
            import matplotlib.pyplot as plt

            plt.show(block=False)
        else:
            self.say(f"plot of {', '.join(names)} written to {target}")

    def do_help(self, arg: str) -> None:
        """help [COMMAND] -- list the commands, or describe one"""
        if arg.strip():
            method = getattr(self, f"do_{arg.strip()}", None)
            if method is None:
                raise ValueError(f"unknown command `{arg.strip()}`")
            self.say(method.__doc__)
            return
        rows = [tuple(part.strip() for part in getattr(self, f"do_{name}").__doc__.split(" -- ", 1))
                for name in COMMANDS]
        self._table(["command", "does"], rows)

    def do_quit(self, arg: str) -> bool:
        """quit -- leave the REPL (also `exit` or Ctrl-D)"""
        return True

    do_exit = do_quit

    def do_EOF(self, arg: str) -> bool:
        if self.use_rawinput:
            self.say()
        return True

    complete_show = complete_eqs = complete_vars = complete_value = complete_plot = _complete_names

    def complete_set(self, text, *_):
        if self.model is None:
            return []
        return [n for n in self.model.system.param_names if n.startswith(text)]

    def complete_load(self, text, *_):
        return sorted(p + ("/" if os.path.isdir(p) else "") for p in glob.glob(text + "*")
                      if os.path.isdir(p) or p.endswith(".mph"))

    def complete_help(self, text, *_):
        return [c for c in COMMANDS if c.startswith(text)]

    def completenames(self, text, *ignored):
        return [c for c in COMMANDS + ["exit"] if c.startswith(text)]

    def _table(self, header, rows) -> None:
        widths = [max([len(h)] + [len(str(r[i])) for r in rows]) for i, h in enumerate(header)]
        self.say("  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip())
        self.say("  ".join("-" * w for w in widths))
        for row in rows:
            self.say("  ".join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip())


COMMANDS = ["load", "flat", "vars", "eqs", "show", "structure", "set", "simulate", "plot", "value",
            "help", "quit"]


def _equation_line(eq) -> str:
    """The equation as `mph flatten` prints it: text, origin and file:line."""
    from .compiler.flat import _equation_line as flat_line

    return flat_line(eq)


def _value_text(variable) -> str:
    if variable.binding is not None:
        return str(variable.binding)
    return "" if variable.start is None else f"start {variable.start}"


def run_repl(file: str | None = None, libs=None, model: str | None = None, echo: bool = False) -> int:
    """Run the REPL on stdin/stdout; on a terminal, with readline history kept in ~/.mph_history."""
    interactive = sys.stdin.isatty()
    repl = Repl(libs=libs, stdin=sys.stdin, stdout=sys.stdout, echo=echo and not interactive)
    readline = _readline() if interactive else None
    if file:
        repl.onecmd(f"load {file}" + (f" {model}" if model else ""))
    try:
        _loop(repl)
    finally:
        if readline is not None:
            try:
                readline.set_history_length(HISTORY_LENGTH)
                readline.write_history_file(str(HISTORY_FILE))
            except OSError:
                pass
    return 1 if repl.failed and not interactive else 0


def _loop(repl: Repl) -> None:
    """`cmdloop` until `quit`; Ctrl-C abandons the line (or the running command), not the session."""
    while True:
        try:
            repl.cmdloop()
            return
        except KeyboardInterrupt:
            repl.say("^C")
            repl.intro = None
            if not repl.use_rawinput:  # from a pipe an interrupt ends the script
                raise


def _readline():
    try:
        import readline
    except ImportError:
        return None
    try:
        readline.read_history_file(str(HISTORY_FILE))
    except OSError:
        pass
    readline.set_completer_delims(" \t")
    return readline
