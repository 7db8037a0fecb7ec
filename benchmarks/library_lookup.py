"""Lazy library loading: checking a model that uses one class of a large folder library.

    python benchmarks/library_lookup.py [--classes 1000] [--packages 10] [--repeat 5] [--json OUT]

Generates a library in the Modelica layout (MLS §13.4) in a temporary folder: `Lib/package.mo`,
`Lib/Interfaces.mo` (a pin connector and a partial one-port) and `--packages` sub-packages
`Lib/P01/ ... ` holding `--classes` one-port components in all, one file each, with
`package.order`; and `Lib/Examples/Circuit.mo`, a source-resistor-capacitor circuit that uses
one of the components. It then times, in this process with the parser already built,

- `check`: `mph check`'s work (parse, flatten, structural analysis) for the circuit, which reads
  only the files on the path to the classes it uses;
- `parse_all`: parsing every file of the library, what an eager loader would pay first.

Goal (issue 17): `check` under 0.5 s for 1,000 classes. The best of `--repeat` runs is reported
(wall seconds; each run uses a new lookup world, so nothing is reused between runs but the
parser's tables).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

GOAL_SECONDS = 0.5
"""Issue 17: checking a model that uses one component of a 1,000-class library."""

INTERFACES = """within Lib;
package Interfaces "Connectors and bases"
  connector Pin "An electrical pin"
    Real v "Potential";
    flow Real i "Current into the pin";
  end Pin;
  partial model OnePort "Two pins, voltage across and current through"
    Pin p "Positive pin";
    Pin n "Negative pin";
    Real v "Voltage p.v - n.v";
    Real i "Current from p to n";
  equation
    v = p.v - n.v;
    0 = p.i + n.i;
    i = p.i;
  end OnePort;
end Interfaces;
"""

COMPONENT = """within Lib.{package};
model {name} "Generated resistor number {number}"
  extends Lib.Interfaces.OnePort;
  parameter Real R = {number} "Resistance";
  parameter Real T = 300 "Temperature (unused: makes the file realistic)";
equation
  v = R*i;
end {name};
"""

EXAMPLE = """within Lib.Examples;
model Circuit "A source, one generated resistor, a capacitor and the ground"
  Lib.{package}.{name} r "The generated component";
  Lib.Examples.Capacitor c(v(start = 0, fixed = true)) "Load";
  Lib.Examples.Source s "1 V";
  Lib.Examples.Ground g "Reference";
equation
  connect(s.p, r.p);
  connect(r.n, c.p);
  connect(c.n, s.n);
  connect(s.n, g.p);
end Circuit;
"""

EXTRAS = {
    "Capacitor": """within Lib.Examples;
model Capacitor "Ideal capacitor"
  extends Lib.Interfaces.OnePort;
  parameter Real C = 1e-3 "Capacitance";
equation
  i = C*der(v);
end Capacitor;
""",
    "Source": """within Lib.Examples;
model Source "Constant 1 V"
  extends Lib.Interfaces.OnePort;
equation
  v = 1;
end Source;
""",
    "Ground": """within Lib.Examples;
model Ground "Zero potential"
  Lib.Interfaces.Pin p "Grounded pin";
equation
  p.v = 0;
end Ground;
""",
}


def write_library(root: Path, classes: int, packages: int) -> tuple[str, int]:
    """Write the generated library under `root`; return the circuit's full name and the file count."""
    lib = root / "Lib"
    lib.mkdir(parents=True)
    (lib / "package.mo").write_text('package Lib "A generated library"\nend Lib;\n')
    (lib / "Interfaces.mo").write_text(INTERFACES)
    names = [f"P{k:02d}" for k in range(1, packages + 1)]
    (lib / "package.order").write_text("Interfaces\n" + "".join(f"{n}\n" for n in names) + "Examples\n")
    per_package = -(-classes // packages)
    for index, package in enumerate(names):
        folder = lib / package
        folder.mkdir()
        (folder / "package.mo").write_text(f"within Lib;\npackage {package}\nend {package};\n")
        members = [f"R{index * per_package + j + 1:04d}" for j in range(per_package)
                   if index * per_package + j < classes]
        (folder / "package.order").write_text("".join(f"{m}\n" for m in members))
        for member in members:
            (folder / f"{member}.mo").write_text(COMPONENT.format(package=package, name=member,
                                                                  number=int(member[1:])))
    examples = lib / "Examples"
    examples.mkdir()
    (examples / "package.mo").write_text("within Lib;\npackage Examples\nend Examples;\n")
    middle = names[len(names) // 2]
    chosen = (lib / middle / "package.order").read_text().split()[0]
    (examples / "Circuit.mo").write_text(EXAMPLE.format(package=middle, name=chosen))
    for name, text in EXTRAS.items():
        (examples / f"{name}.mo").write_text(text)
    (examples / "package.order").write_text("Circuit\nCapacitor\nSource\nGround\n")
    return "Lib.Examples.Circuit", sum(1 for _ in lib.rglob("*.mo"))


def time_check(root: Path, model: str) -> tuple[float, int, dict]:
    """Seconds of parse + flatten + structural analysis of `model`, the files read, and the report."""
    from mphlang.session import load

    started = time.perf_counter()
    session = load(None, model, libs=[str(root)])
    report = session.check()
    seconds = time.perf_counter() - started
    return seconds, len(session.flat.sources.files), dict(report)


def time_parse_all(root: Path) -> float:
    """Seconds to parse every file of the library (what an eager loader does before any lookup)."""
    from mphlang.lang.parser import parse_file

    started = time.perf_counter()
    for path in sorted(root.rglob("*.mo")):
        parse_file(path)
    return time.perf_counter() - started


def measure(classes: int = 1000, packages: int = 10, repeat: int = 5) -> dict:
    """The numbers of one benchmark run (see the module docstring)."""
    from mphlang.lang.parser import grammar

    grammar()  # build the parser first: its one-time cost is not the library's
    with tempfile.TemporaryDirectory(prefix="mph-library-") as scratch:
        root = Path(scratch)
        model, files = write_library(root, classes, packages)
        runs = [time_check(root, model) for _ in range(repeat)]
        check_seconds = min(seconds for seconds, _, _ in runs)
        _, read, report = runs[0]
        parse_all = time_parse_all(root)
    return {"classes": classes, "files": files, "files_read": read, "check_seconds": check_seconds,
            "parse_all_seconds": parse_all, "goal_seconds": GOAL_SECONDS,
            "equations": report.get("equations"), "states": report.get("states")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--classes", type=int, default=1000, help="generated components (default 1000)")
    parser.add_argument("--packages", type=int, default=10, help="sub-packages they are spread over")
    parser.add_argument("--repeat", type=int, default=5, help="check runs; the best is reported")
    parser.add_argument("--json", type=Path, help="write the numbers here")
    args = parser.parse_args(argv)
    result = measure(args.classes, args.packages, args.repeat)
    verdict = "within" if result["check_seconds"] < GOAL_SECONDS else "OVER"
    print(f"library: {result['classes']} classes in {result['files']} files; the model reads "
          f"{result['files_read']} of them")
    print(f"check (parse + flatten + structure): {result['check_seconds']:.3f} s "
          f"({verdict} the {GOAL_SECONDS} s goal)")
    print(f"parsing every file instead: {result['parse_all_seconds']:.2f} s")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
