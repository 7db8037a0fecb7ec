"""On-disk cache of generated model code, so a second run does not compile again.

The key hashes everything the generated code depends on: the model file,
every `.mph` file of the library roots, the model name and the compiler's
own source. A hit loads the generated module and builds the DAESystem
without parsing, flattening or analysing anything.
"""

from __future__ import annotations

import hashlib
import importlib.util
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


def model_key(model_file: Path, model_name: str | None, roots: list[Path]) -> str:
    """The cache key of one model: the compiler, the model name and file, and the library files."""
    digest = hashlib.sha256(_compiler_fingerprint().encode())
    digest.update(str(model_name).encode())
    digest.update(model_file.read_bytes())
    for root in roots:
        if root.is_dir():
            # exactly the files lookup can read (library.find_package_file): a model's own folder
            # may be large, and a recursive walk of it on every run would be wasted start-up time
            for path in sorted(root.glob("*.mph")) + sorted(root.glob("*/package.mph")):
                digest.update(str(path.relative_to(root)).encode())
                digest.update(path.read_bytes())
    return digest.hexdigest()[:32]


def load(key: str) -> str | None:
    """The cached generated source for `key`, or None."""
    path = cache_dir() / f"{key}.py"
    try:
        return path.read_text()
    except OSError:
        return None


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


def store(key: str, source: str) -> None:
    """Save generated source and its bytecode under `key` (atomically; failing to write is no error)."""
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for suffix, data in ((".bin", marshal.dumps(compile(source, _filename(key), "exec"))),
                             (".py", source.encode())):
            tmp = folder / f".{key}{suffix}.{os.getpid()}.tmp"
            tmp.write_bytes(data)
            tmp.replace(folder / f"{key}{suffix}")
    except OSError:
        pass
