"""Every package under the mapped folders, and every `.mph` data file, reaches the wheel.

A subpackage missing from `[tool.setuptools] packages` silently vanishes
from the wheel while an editable install still works; this test catches it.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def _expected_packages() -> set[str]:
    expected = set()
    for package, folder in CONFIG["package-dir"].items():
        base = ROOT / folder
        for init in base.rglob("__init__.py"):
            rel = init.parent.relative_to(base).parts
            expected.add(".".join((package,) + rel))
    return expected


def test_every_package_is_listed():
    missing = _expected_packages() - set(CONFIG["packages"])
    assert not missing, f"add to [tool.setuptools] packages: {sorted(missing)}"


def test_every_listed_package_exists():
    dirs = CONFIG["package-dir"]
    for package in CONFIG["packages"]:
        folder = dirs.get(package)
        if folder is None:
            parent = max((p for p in dirs if package.startswith(p + ".")), key=len)
            folder = dirs[parent] + "/" + package[len(parent) + 1:].replace(".", "/")
        assert (ROOT / folder / "__init__.py").is_file(), package


def test_every_data_file_is_covered_by_package_data():
    """Every grammar, library file and package.order is matched by a package-data glob of its package.

    A data file belongs to the nearest enclosing Python package (library sub-folders are plain
    folders); setuptools expands the patterns as globs from that package's folder (`**` recursive).
    """
    data = CONFIG.get("package-data", {})
    for package, folder in CONFIG["package-dir"].items():
        base = ROOT / folder
        for path in base.rglob("*"):
            if not path.is_file() or not (path.suffix in (".mph", ".lark") or path.name == "package.order"):
                continue
            owner_dir = path.parent
            while owner_dir != base and not (owner_dir / "__init__.py").is_file():
                owner_dir = owner_dir.parent
            owner = ".".join((package,) + owner_dir.relative_to(base).parts)
            covered = {match for pattern in data.get(owner, []) for match in owner_dir.glob(pattern)}
            assert path in covered, f"{path} not in package-data of {owner}"
