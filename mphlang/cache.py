"""On-disk cache of generated model code, so a second run does not compile again.

The key hashes what is known before compiling: the compiler's own source, the
model name, the model file (path and bytes) and the library roots. Beside the
generated code, `store` writes the files the compilation read (the library is
read lazily, so only those), each with its digest, and how each top-level name
was found; `load` answers only if every one of those files is unchanged and every
name still leads to the same file. A hit loads the generated module and builds
the DAESystem without parsing, flattening or analysing anything.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import linecache
import marshal
import os
import sys
from functools import lru_cache
from pathlib import Path

from . import __version__

_PACKAGE_ROOT = Path(__file__).resolve().parent


def cache_dir() -> Path:
    """`$MPH_CACHE_DIR`, else `$XDG_CACHE_HOME/mphlang`, else `~/.cache/mphlang`."""
    if os.environ.get("MPH_CACHE_DIR"):
        return Path(os.environ["MPH_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mphlang"


@lru_cache(maxsize=1)
def _compiler_fingerprint() -> str:
    """Hash of the compiler's and front end's sources (so a changed compiler misses the cache).

    The folders are found by `find_spec` without importing the packages: a cache hit must not
    pay for loading symengine and the parser.
    """
    digest = hashlib.sha256(__version__.encode())
    digest.update(sys.implementation.cache_tag.encode())  # cached bytecode is per Python version
    for package in ("mphlang.compiler", "mphlang.lang"):
        for folder in importlib.util.find_spec(package).submodule_search_locations:
            folder = Path(folder)
            for path in sorted(folder.rglob("*.py")) + sorted(folder.rglob("*.lark")):
                digest.update(path.read_bytes())
    return digest.hexdigest()


def model_key(model_file: Path | None, model_name: str | None, roots: list[Path],
              modifiers: dict | None = None) -> str:
    """The cache key of one model: the compiler, the model name, file and path, the library roots,
    and the modifiers of a structural parameter change (`Model.simulate(params={"N": 2000})`)."""
    digest = hashlib.sha256(_compiler_fingerprint().encode())
    digest.update(str(model_name).encode())
    if modifiers:
        digest.update(repr(sorted((name, float(value)) for name, value in modifiers.items())).encode())
    if model_file is not None:
        # the generated code quotes source locations (file:line:col): the same text elsewhere is another model
        digest.update(str(model_file.resolve()).encode())
        digest.update(model_file.read_bytes())
    for root in roots:
        digest.update(b"\0" + str(root).encode())
    return digest.hexdigest()[:32]


def load(key: str) -> str | None:
    """The cached generated source for `key`, or None (also when a file it was compiled from changed)."""
    folder = cache_dir()
    try:
        sources = json.loads((folder / f"{key}.sources.json").read_text())
        if not _sources_unchanged(sources):
            return None
        return (folder / f"{key}.py").read_text()
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _sources_unchanged(sources: dict) -> bool:
    """Every file read has its recorded digest, and every top-level name leads to the same file."""
    from .library import find_class_file

    for path, digest in sources["files"].items():
        try:
            if hashlib.sha256(Path(path).read_bytes()).hexdigest() != digest:
                return False
        except OSError:
            return False
    roots = [Path(r) for r in sources["roots"]]
    for name, (seen, used) in sources["top_level"].items():
        now = [str(found.path) for found in (find_class_file(root, name) for root in roots) if found is not None]
        if (now[:len(seen)] if used else now) != list(seen):
            return False
    return True


def _filename(key: str) -> str:
    return f"<mphlang-cache:{key}>"


def load_namespace(key: str, source: str) -> dict | None:
    """The executed generated module from its cached bytecode (compiling a large model's source
    takes seconds; unmarshalling its code object does not), or None without bytecode."""
    try:
        code = marshal.loads((cache_dir() / f"{key}.bin").read_bytes())
    except (OSError, ValueError, EOFError, TypeError):
        return None
    filename = _filename(key)
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    namespace: dict = {"__name__": f"mphlang_cached_{key[:12]}"}
    exec(code, namespace)  # noqa: S102 - our generated code, written by `store`
    return namespace


def load_facts(key: str) -> dict | None:
    """What `store` kept about the model besides its code (its structural parameters), or None."""
    try:
        facts = json.loads((cache_dir() / f"{key}.json").read_text())
    except (OSError, ValueError):
        return None
    return facts if isinstance(facts, dict) else None


def store(key: str, source: str, facts: dict | None = None, sources=None) -> None:
    """Save generated source, its bytecode, `facts` (JSON) and the files it came from (a
    `compiler.flat.Sources`) under `key` (atomically; failing to write is no error)."""
    folder = cache_dir()
    record = {"files": dict(sources.files), "top_level": dict(sources.top_level), "roots": list(sources.roots)} \
        if sources is not None else {"files": {}, "top_level": {}, "roots": []}
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for suffix, data in ((".json", json.dumps(facts or {}).encode()),
                             (".bin", marshal.dumps(compile(source, _filename(key), "exec"))),
                             (".py", source.encode()), (".sources.json", json.dumps(record).encode())):
            tmp = folder / f".{key}{suffix}.{os.getpid()}.tmp"
            tmp.write_bytes(data)
            tmp.replace(folder / f"{key}{suffix}")
    except OSError:
        pass
