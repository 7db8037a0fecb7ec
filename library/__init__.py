"""`mphlang.library`: the bundled `.mph` standard library and its locator."""

from __future__ import annotations

import os
from pathlib import Path

LIBRARY_DIR = Path(__file__).resolve().parent
"""The folder holding the bundled `.mph` packages."""


def library_roots(extra: list[str] | None = None) -> list[Path]:
    """Folders searched for top-level packages, in order.

    `--lib DIR` entries first, then `MPHPATH` (`:`-separated), then the
    bundled library.
    """
    roots = [Path(p) for p in (extra or [])]
    roots += [Path(p) for p in os.environ.get("MPHPATH", "").split(os.pathsep) if p]
    roots.append(LIBRARY_DIR)
    return roots


def find_package_file(name: str, roots: list[Path]) -> Path | None:
    """The file defining top-level class `name`: `ROOT/name.mph` or `ROOT/name/package.mph`."""
    for root in roots:
        for candidate in (root / f"{name}.mph", root / name / "package.mph"):
            if _is_file(candidate):
                return candidate
    return None


def _is_file(path: Path) -> bool:
    """Whether `path` is a file; False for a name the system cannot look up (too long, say)."""
    try:
        return path.is_file()
    except OSError:  # ENAMETOOLONG and the like: a 300-character class name is just not found
        return False
