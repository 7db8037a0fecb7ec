"""Split a one-file package into the folder layout of Modelica libraries (MLS §13.4).

    python scripts/split_library.py library/Electrical.mph            # writes library/Electrical/
    python scripts/split_library.py Lib.mo --out DIR [--keep]          # DIR/Lib/, the .mo suffix kept

`P.mph` holding `package P ... end P;` becomes the folder `P/` with `package.mph` (the file's
leading comment, the package's description, its non-class elements and annotation), one file
per nested class (`within P;`, the comment lines right above the class, the class text
unindented) and `package.order` listing the classes in their original order. A nested package
is split in turn into its own folder. Section rulers (`// ----- name`) become a comment in
`package.mph` naming the classes of each section. The one-file package is removed unless `--keep`.
The text of each class is copied as written (comments, layout); only the indentation changes.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from mphlang.lang import ast
from mphlang.lang.parser import parse, parse_file

RULER = re.compile(r"^\s*//\s*-{5,}\s*(?P<name>.*?)\s*$")
COMMENT = re.compile(r"^\s*//")


def split(path: Path, out: Path, keep: bool = False) -> Path:
    """Write the folder of the package in `path` under `out`; return the folder."""
    module = parse_file(path)
    if len(module.classes) != 1 or module.classes[0].restriction != "package":
        raise SystemExit(f"{path}: expected one package, found {[c.name for c in module.classes]}")
    lines = path.read_text().splitlines()
    within = module.within.dotted if module.within is not None else ""
    folder = write_package(module.classes[0], lines, within, out, path.suffix)
    if not keep:
        path.unlink()
    return folder


def write_package(package: ast.ClassDef, lines: list[str], within: str, out: Path, suffix: str) -> Path:
    """`out/NAME/` with package.SUFFIX, one file per nested class and package.order."""
    folder = out / package.name
    folder.mkdir(parents=True, exist_ok=True)
    nested = [e for e in package.body.elements if isinstance(e, ast.ClassDef)]
    full = f"{within}.{package.name}" if within else package.name
    moved: set[int] = set()  # 0-based lines that leave package.mph
    sections: list[tuple[str, list[str]]] = []
    for cls in nested:
        first, last = cls.span.line - 1, cls.span.end_line - 1
        first = _attached_comments(lines, first)
        section = _section_above(lines, first)
        if section is not None and (not sections or sections[-1][0] != section):
            sections.append((section, []))
        if sections:
            sections[-1][1].append(cls.name)
        moved |= set(range(first, last + 1))
        text = [f"within {full};"] + _dedent(lines[first:last + 1])
        if cls.restriction == "package" and any(isinstance(e, ast.ClassDef) for e in cls.body.elements):
            # a nested package becomes a sub-folder: split its own text (re-parsed for its spans)
            inner = parse("\n".join(text) + "\n", f"{cls.name}{suffix}").classes[0]
            write_package(inner, text, full, folder, suffix)
        else:
            (folder / f"{cls.name}{suffix}").write_text("\n".join(text) + "\n")
    moved |= {i for i, line in enumerate(lines) if RULER.match(line) and _inside(package, i)}
    (folder / "package.order").write_text("".join(f"{c.name}\n" for c in nested))
    (folder / f"package{suffix}").write_text(_package_text(package, lines, moved, within, sections))
    return folder


def _attached_comments(lines: list[str], first: int) -> int:
    """The first line of the comment block right above line `first` (rulers excluded)."""
    while first > 0 and COMMENT.match(lines[first - 1]) and not RULER.match(lines[first - 1]):
        first -= 1
    return first


def _section_above(lines: list[str], first: int) -> str | None:
    """The name of the ruler above line `first` with only blank lines between, else None."""
    index = first - 1
    while index >= 0 and not lines[index].strip():
        index -= 1
    match = RULER.match(lines[index]) if index >= 0 else None
    return match.group("name") if match else None


def _inside(package: ast.ClassDef, index: int) -> bool:
    return package.span.line - 1 < index < package.span.end_line - 1


def _dedent(block: list[str]) -> list[str]:
    width = min((len(line) - len(line.lstrip()) for line in block if line.strip()), default=0)
    return [line[width:] if line.strip() else "" for line in block]


def _package_text(package: ast.ClassDef, lines: list[str], moved: set[int], within: str,
                  sections: list[tuple[str, list[str]]]) -> str:
    """The package's own file: its lines without the moved ones, blank runs collapsed, sections named."""
    kept = [line for i, line in enumerate(lines) if i not in moved and not line.lstrip().startswith("within ")]
    text: list[str] = [f"within {within};"] if within else []
    for line in kept:
        if line.strip() or (text and text[-1].strip()):
            text.append(line)
    start = next(i for i, line in enumerate(text) if re.match(rf"\s*(\w+\s+)*package\s+{package.name}\b", line))
    if sections:
        listing = ["// Classes by section (package.order keeps this order):"]
        listing += [f"//   {name}: {', '.join(names)}" for name, names in sections]
        text[start:start] = listing
    while len(text) > 1 and not text[-2].strip():
        del text[-2]
    return "\n".join(text) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="+", type=Path, help="one-file packages (.mph or .mo)")
    parser.add_argument("--out", type=Path, default=None, help="where to write (default: beside each file)")
    parser.add_argument("--keep", action="store_true", help="keep the one-file package")
    args = parser.parse_args(argv)
    for path in args.files:
        folder = split(path, args.out or path.parent, args.keep)
        print(f"{path} -> {folder}/ ({len(list(folder.iterdir())) - 2} classes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
