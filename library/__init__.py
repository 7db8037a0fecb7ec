"""`mphlang.library`: the bundled `.mph` standard library and the locator of library files.

Libraries use the Modelica layout (MLS §13.4): a top-level class `P` of a root
folder is the file `ROOT/P.mph` (or `P.mo`), or the folder `ROOT/P/` holding
`package.mph` (or `package.mo`). A class `X` of a folder package is the file
`P/X.mph` or the folder `P/X/` with its own `package.mph`; `P/package.order`
lists the classes in their display order. This module only finds files (no
parsing): `compiler.lookup` asks it for one name at a time, so a large library is
read only as far as a model needs it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

LIBRARY_DIR = Path(__file__).resolve().parent
"""The folder holding the bundled `.mph` packages."""

EXTENSIONS = (".mph", ".mo")
"""Suffixes of model files, in order of preference when both exist."""


@dataclass(frozen=True)
class ClassFile:
    """Where a library class is defined."""

    path: Path
    """The file to parse: `X.mph`, or `X/package.mph` for a folder package."""
    folder: Path | None = None
    """The package's folder (its other classes are files there), None for a single-file class."""


def library_roots(extra: list[str] | None = None) -> list[Path]:
    """Folders searched for top-level classes, in order, without repeats.

    `--lib DIR` entries first, then `MPHPATH`, then `MODELICAPATH` (both
    `os.pathsep`-separated, as Modelica tools read it), then the bundled library.
    """
    roots = [Path(p) for p in (extra or [])]
    for variable in ("MPHPATH", "MODELICAPATH"):
        roots += [Path(p) for p in os.environ.get(variable, "").split(os.pathsep) if p]
    roots.append(LIBRARY_DIR)
    unique: list[Path] = []
    for root in roots:
        if root not in unique:
            unique.append(root)
    return unique


def find_class_file(folder: Path, name: str) -> ClassFile | None:
    """Class `name` of `folder` (a root or a package folder): `name.mph|.mo` or `name/package.mph|.mo`."""
    for suffix in EXTENSIONS:
        candidate = folder / f"{name}{suffix}"
        if _is_file(candidate):
            return ClassFile(candidate)
    package = package_file(folder / name)
    return ClassFile(package, folder / name) if package is not None else None


def find_top_level(name: str, roots: list[Path]) -> ClassFile | None:
    """The file of top-level class `name`: the first root that has it."""
    for root in roots:
        found = find_class_file(root, name)
        if found is not None:
            return found
    return None


def find_package_file(name: str, roots: list[Path]) -> Path | None:
    """The file defining top-level class `name` (see `find_top_level`), or None."""
    found = find_top_level(name, roots)
    return found.path if found is not None else None


def package_file(folder: Path) -> Path | None:
    """`folder/package.mph` or `folder/package.mo` when `folder` is a package folder, else None."""
    for suffix in EXTENSIONS:
        candidate = folder / f"package{suffix}"
        if _is_file(candidate):
            return candidate
    return None


def folder_entries(folder: Path) -> list[str]:
    """Names of the classes stored as files or folders in `folder`, in `package.order` order.

    Names `package.order` lists come first, in its order; the others follow sorted.
    """
    names = set()
    try:
        children = list(folder.iterdir())
    except OSError:
        return []
    for child in children:
        if child.is_file() and child.suffix in EXTENSIONS and child.stem != "package":
            names.add(child.stem)
        elif child.is_dir() and package_file(child) is not None:
            names.add(child.name)
    ordered = [n for n in read_package_order(folder) if n in names]
    return ordered + sorted(names - set(ordered))


def read_package_order(folder: Path) -> list[str]:
    """The names listed in `folder/package.order` (one per line; [] when there is none)."""
    try:
        text = (folder / "package.order").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return []
    return [line.strip() for line in text.splitlines() if line.strip()]


def top_level_names(roots: list[Path]) -> list[str]:
    """Every top-level class name the roots offer (for suggestions; nothing is parsed)."""
    names: list[str] = []
    for root in roots:
        for name in folder_entries(root) if root.is_dir() else ():
            if name not in names:
                names.append(name)
    return names


def root_of(file: Path, within: tuple[str, ...]) -> Path | None:
    """The library root a file with `within A.B;` lies in, when its folders are named `A/B/`; else None.

    `ROOT/A/B/X.mo` (and `ROOT/A/B/X/package.mo` for a package X) gives ROOT.
    """
    folder = file.resolve().parent
    if file.stem == "package":
        folder = folder.parent  # the package's own folder is not part of `within`
    for part in reversed(within):
        if folder.name != part or package_file(folder) is None:
            return None
        folder = folder.parent
    return folder


def _is_file(path: Path) -> bool:
    """Whether `path` is a file; False for a name the system cannot look up (too long, say)."""
    try:
        return path.is_file()
    except OSError:  # ENAMETOOLONG and the like: a 300-character class name is just not found
        return False
