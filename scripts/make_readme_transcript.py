"""Regenerate the marked sections of README.md by running the commands they show.

    python scripts/make_readme_transcript.py          # rewrite README.md
    python scripts/make_readme_transcript.py --check  # exit 1 if README.md is out of date

A section lies between `<!-- BEGIN generated:NAME -->` and `<!-- END generated:NAME -->`.
The transcripts come from running the installed `mph` command in a scratch folder
with an empty cache; the tour, library and model tables come from the files
themselves. `normalise` blanks what changes from run to run (seconds, the
scratch folder), so tests/e2e/test_cli.py can compare the README with a fresh run.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MARK = re.compile(r"(<!-- BEGIN generated:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- END generated:(?P=name) -->)",
                  re.S)

CLI_COMMANDS = [
    "mph check models/mechanical/CartesianPendulum.mph",
    "mph simulate models/electrical/RLC.mph -p r.R=15 -o rlc.csv",
    "mph linearize models/mechanical/DampedOscillator.mph",
]
REPL_FILE = "models/electrical/RLC.mph"
REPL_LINES = ["vars c.*", "show c.v", "structure", "set r.R 15", "simulate", "value c.v 0.002",
              "help set", "quit"]
TOUR = [("electrical", "models/electrical/RLC.mph"), ("mechanical", "models/mechanical/DampedOscillator.mph"),
        ("hydraulic", "models/hydraulic/FillVolume.mph"), ("control", "models/control/PILoop.mph"),
        ("events", "models/events/BouncingBall.mph")]


def mph_command() -> list[str]:
    """The `mph` console script next to this Python, else the one on PATH."""
    script = Path(sys.executable).with_name("mph")
    return [str(script)] if script.exists() else [shutil.which("mph") or "mph"]


def run(command: str, cwd: Path, stdin: str | None = None) -> str:
    """Run `command` (paths relative to the repository) in `cwd`; stdout and stderr as shown on a terminal."""
    args = [str(ROOT / a) if (ROOT / a).is_file() else a for a in command.split()[1:]]
    env = dict(os.environ, MPH_CACHE_DIR=str(cwd / "cache"), MPLBACKEND="Agg", COLUMNS="100")
    done = subprocess.run(mph_command() + args, cwd=cwd, env=env, input=stdin, capture_output=True,
                          text=True, timeout=300)
    return (done.stdout + done.stderr).replace(str(ROOT) + os.sep, "")


def cli_section(scratch: Path) -> str:
    parts = [f"$ {command}\n{run(command, scratch)}" for command in CLI_COMMANDS]
    return "```console\n" + "\n".join(parts) + "```\n"


def repl_section(scratch: Path) -> str:
    script = "\n".join(REPL_LINES) + "\n"
    text = run(f"mph repl --echo {REPL_FILE}", scratch, stdin=script)
    pipe = "printf '" + "\\n".join(REPL_LINES) + "\\n' | mph repl --echo " + REPL_FILE
    return ("On a terminal `mph repl models/electrical/RLC.mph` prompts with `mph> `; the same session\n"
            f"from a pipe (`--echo` prints each command):\n\n```console\n$ {pipe}\n{text}```\n")


def tour_section() -> str:
    parts = []
    for domain, path in TOUR:
        source = (ROOT / path).read_text().rstrip()
        parts.append(f"**{domain}** ([{path}]({path})): `mph simulate {path}`\n\n```modelica\n{source}\n```\n")
    return "\n".join(parts)


def library_section() -> str:
    """One row per library package (a folder): its classes by kind, in package.order order."""
    from mphlang.compiler.lookup import ClassWorld
    from mphlang.library import LIBRARY_DIR, top_level_names

    world = ClassWorld([])
    rows = ["| package | description | classes |", "|---|---|---|"]
    for name in sorted(top_level_names([LIBRARY_DIR])):
        package = world.top_level(name)
        classes = [found.cls for found in (world.member(package, n) for n in world.member_names(package))
                   if found is not None and found.cls is not None]
        names = ", ".join(f"{'*' if c.cdef.partial else ''}{c.name}" for c in classes)
        rows.append(f"| [{name}](library/{name}/) | {package.cdef.description} | {names} |")
    return "\n".join(rows) + "\n\n`*` marks partial classes (bases to extend).\n"


def models_section() -> str:
    """One row per example model: file and the class description."""
    from mphlang.lang.parser import parse_file

    rows = ["| model | what it shows |", "|---|---|"]
    for path in sorted((ROOT / "models").glob("*/*.mph")):
        relative = path.relative_to(ROOT).as_posix()
        for model in parse_file(str(path)).classes:
            rows.append(f"| [{relative}]({relative}) | {model.description} |")
    return "\n".join(rows) + "\n"


def sections() -> dict[str, str]:
    """The generated text of every marked section."""
    scratch = Path(tempfile.mkdtemp(prefix="mph-readme-"))
    try:
        return {"cli-transcript": cli_section(scratch), "repl-transcript": repl_section(scratch),
                "tour": tour_section(), "library": library_section(), "models": models_section()}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def replace_sections(text: str, generated: dict[str, str]) -> str:
    """`text` with the body of each marked section replaced by `generated[name]`."""
    missing = set(generated) - {m.group("name") for m in MARK.finditer(text)}
    if missing:
        raise ValueError(f"README.md has no marked section {', '.join(sorted(missing))}")
    return MARK.sub(lambda m: m.group(1) + generated[m.group("name")] + m.group(4), text)


def normalise(text: str) -> str:
    """Blank what differs between runs: seconds and progress times."""
    return re.sub(r"\d+\.\d+ s\b", "#.## s", text)


def main(argv: list[str]) -> int:
    text = README.read_text()
    updated = replace_sections(text, sections())
    if "--check" in argv:
        if normalise(updated) != normalise(text):
            print("README.md is out of date: run python scripts/make_readme_transcript.py", file=sys.stderr)
            return 1
        return 0
    README.write_text(updated)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
