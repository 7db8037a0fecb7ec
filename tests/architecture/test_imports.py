"""The import rules of ARCHITECTURE.md, checked on our sources with `ast`.

If this fails, rethink the design; do not loosen the test.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
STAGES = ("lang", "compiler", "runtime", "library", "mphlang")
INTEGER_ONLY = {"graph", "matching", "pantelides", "dummy", "blt", "tearing", "dm"}
SYMBOLIC = {"sympy", "symengine"}


def _module_of(path: Path, root: Path = ROOT) -> str:
    """Dotted module name under the `mphlang` namespace (e.g. `compiler.structure.blt`)."""
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, root: Path = ROOT) -> list[str]:
    """Every module imported by `path`, relative imports resolved to our stage names."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = _module_of(path, root).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                # `from ..lang import x` inside compiler/: the parent of our stages is the mphlang namespace
                names.append(".".join(base + ([node.module] if node.module else [])))
                if not node.module:
                    names += [".".join(base + [a.name]) for a in node.names]
            else:
                names.append(node.module or "")
    return [_normalise(n) for n in names if n]


def _normalise(name: str) -> str:
    """`mphlang.compiler.x` and `compiler.x` both become `compiler.x`; `mphlang` stays."""
    if name.startswith("mphlang."):
        rest = name[len("mphlang."):]
        if rest.split(".")[0] in STAGES:
            return rest
    return name


def _sources(stage: str) -> list[Path]:
    return sorted((ROOT / stage).rglob("*.py"))


def _ours(name: str) -> str | None:
    top = name.split(".")[0]
    return top if top in STAGES else None


def _violations(stage: str, allowed) -> list[str]:
    bad = []
    for path in _sources(stage):
        for name in _imports(path):
            if not allowed(path, name):
                bad.append(f"{path.relative_to(ROOT)} imports {name}")
    return bad


def test_lang_imports_lark_and_nothing_of_ours():
    def allowed(path, name):
        return _ours(name) in (None, "lang")
    assert _violations("lang", allowed) == []


def test_compiler_imports_only_lang_library_and_the_runtime_contract():
    def allowed(path, name):
        ours = _ours(name)
        if ours in (None, "lang", "library", "compiler"):
            return True
        return ours == "runtime" and name in ("runtime", "runtime.system")
    assert _violations("compiler", allowed) == []


def test_runtime_sees_numpy_and_scipy_only():
    def allowed(path, name):
        top = name.split(".")[0]
        if top in SYMBOLIC or top == "lark":
            return False
        return _ours(name) in (None, "runtime")
    assert _violations("runtime", allowed) == []


def test_integer_structure_algorithms_never_import_symbolic_engines():
    def allowed(path, name):
        if path.stem not in INTEGER_ONLY or path.parent.name != "structure":
            return True
        return name.split(".")[0] not in SYMBOLIC and not name.startswith("compiler.symbolic")
    assert _violations("compiler", allowed) == []


@pytest.mark.parametrize("stage", ["lang", "compiler", "runtime", "library"])
def test_no_stage_imports_the_api_package(stage):
    def allowed(path, name):
        return name != "mphlang" and not (name.startswith("mphlang.") and _ours(name) is None)
    assert _violations(stage, allowed) == []


def test_the_checker_sees_a_crossing_import(tmp_path):
    """The rule machinery itself must be able to fail (on a probe laid out like our tree)."""
    bad = tmp_path / "runtime" / "_probe_bad_import.py"
    bad.parent.mkdir()
    bad.write_text("from ..compiler import flat\nimport sympy\n")
    names = _imports(bad, root=tmp_path)
    assert "compiler" in names and "sympy" in names


# ---------------------------------------------------------------- the symbolic engine behind one adapter

ADAPTER = ROOT / "compiler" / "symengine_api.py"
ENGINE_ALIASES = {"se", "symengine"}


def _engine_kind_tests(path: Path) -> list[str]:
    """Places in `path` that decide what kind an expression is without the adapter: a class *name*
    (`type(x).__name__`, `x.__class__`), `isinstance` on an engine class other than `Basic`, or an
    import of the engine's private modules (`symengine.lib...`)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        where = f"{path.name}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.Attribute) and node.attr == "__name__" and isinstance(node.value, ast.Call) \
                and isinstance(node.value.func, ast.Name) and node.value.func.id == "type":
            found.append(f"{where}: type(...).__name__")
        elif isinstance(node, ast.Attribute) and node.attr == "__class__":
            found.append(f"{where}: .__class__")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "isinstance" \
                and len(node.args) == 2:
            classes = node.args[1].elts if isinstance(node.args[1], ast.Tuple) else [node.args[1]]
            for cls in classes:
                if isinstance(cls, ast.Attribute) and isinstance(cls.value, ast.Name) \
                        and cls.value.id in ENGINE_ALIASES and cls.attr != "Basic":
                    found.append(f"{where}: isinstance(..., {cls.value.id}.{cls.attr})")
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("symengine."):
            found.append(f"{where}: from {node.module} import ...")
    return found


def _printed_text_tests(path: Path) -> list[str]:
    """`"<" in str(expr)`-style decisions: membership tests on the printed text of a value."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare) and any(isinstance(op, (ast.In, ast.NotIn)) for op in node.ops):
            for side in node.comparators:
                if isinstance(side, ast.Call) and isinstance(side.func, ast.Name) and side.func.id in ("str", "repr"):
                    found.append(f"{path.name}:{node.lineno}: ... in {side.func.id}(...)")
    return found


def _engine_users() -> list[Path]:
    """Our modules that import the symbolic engine (sympy or symengine), but the adapter."""
    return [path for stage in STAGES for path in _sources(stage)
            if path != ADAPTER and any(name.split(".")[0] in SYMBOLIC for name in _imports(path))]


def test_expression_kinds_are_decided_by_the_adapter_only():
    """symengine renames classes between releases (0.16: `FunctionSymbol` -> `AppliedUndef`):
    one module maps its public classes to our kinds, by `isinstance`."""
    assert [hit for path in _engine_users() for hit in _engine_kind_tests(path)] == []


def test_no_decision_reads_printed_text():
    """A release may print an expression differently; code and events must not depend on it."""
    assert [hit for path in _engine_users() for hit in _printed_text_tests(path)] == []


def test_the_adapter_checks_can_fail(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("import symengine as se\nfrom symengine.lib.symengine_wrapper import Boolean\n"
                     "k = type(x).__name__\nb = isinstance(x, se.FunctionSymbol)\nc = x.__class__\n"
                     "d = '<' not in str(x)\ne = isinstance(x, se.Basic)\n")
    assert len(_engine_kind_tests(probe)) == 4
    assert len(_printed_text_tests(probe)) == 1
