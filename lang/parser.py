"""`.mph` text -> `ast.Module` with the LALR grammar of `grammar.lark`.

`parse(text, filename)` and `parse_file(path)` are the public surface. Both register the source
so diagnostics can quote it, and raise `CompileError` holding every syntax error found (the parser
repairs the text after an error and goes on), never a lark exception. The `EP` error codes are
tabled in `lang/parse_errors.py`.

lark compiles the grammar into LALR tables; `engine.py` runs them with a lean lexer and driver, and
each reduction directly builds its `ast` node with its span (`build_ast.py`), so no lark tree is
built and walked a second time.
"""

from __future__ import annotations

import hashlib
import os
import threading
from pathlib import Path

import lark
from lark import Lark
from lark.exceptions import UnexpectedInput

from . import ast
from .build_ast import UNIT, AstBuilder, callbacks_for
from .diagnostics import CompileError, Diagnostic, DiagnosticSink, Note
from . import limits
from .engine import Driver, Lexer, NestingTooDeep
from .memory import gc_paused
from .parse_errors import decode_source, describe_syntax_error
from .source import SourceFile, Span, register

GRAMMAR = Path(__file__).with_name("grammar.lark")
MAX_SYNTAX_ERRORS = 20
"""Stop after this many syntax errors in one file (later ones are mostly consequences)."""

_LOCK = threading.Lock()
"""One builder per process (it holds the current file and diagnostics): parses are serialised."""
_GRAMMAR: "Grammar | None" = None


class Grammar:
    """The compiled grammar: lark's tables and terminals, our lexer and driver, the AST builder."""

    def __init__(self) -> None:
        self.lark = _compiled_lark()
        self.builder = AstBuilder()
        self.lexer = Lexer(self.lark)
        self.driver = Driver(self.lark, callbacks_for(self.lark, self.builder), UNIT)

    def parse(self, text: str) -> ast.Module:
        """The Module of `text`; lark exceptions on a syntax error, NestingTooDeep past the limit."""
        return self.driver.parse(self.lexer.tokens(text), limits.current().nesting)


def _tables_path() -> Path:
    """Where the compiled LALR tables are kept: `$MPH_CACHE_DIR`, else the user cache folder."""
    base = os.environ.get("MPH_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "mphlang")
    digest = hashlib.sha256(GRAMMAR.read_bytes() + lark.__version__.encode()).hexdigest()[:16]
    return Path(base) / f"grammar-{digest}.lark-tables"


def _compiled_lark() -> Lark:
    """lark's compiled grammar, from the table cache when present (20 ms instead of 350 ms per process).

    The tables are lark's own `save` format, keyed by a hash of the grammar and lark's version;
    a missing, stale or unreadable file just means compiling again.
    """
    path = _tables_path()
    try:
        with open(path, "rb") as handle:
            compiled = Lark.load(handle)
        compiled.ignore_tokens = list(compiled.lexer_conf.ignore)  # not restored by `load`
        return compiled
    except Exception:  # noqa: BLE001 - any problem with the cache file: rebuild it
        pass
    compiled = Lark.open(str(GRAMMAR), parser="lalr", lexer="basic",
                         propagate_positions=False, maybe_placeholders=False)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        with open(tmp, "wb") as handle:
            compiled.save(handle)
        tmp.replace(path)
    except OSError:
        pass
    return compiled


def grammar() -> Grammar:
    """The grammar, compiled once per process (LALR tables take a fraction of a second)."""
    global _GRAMMAR
    if _GRAMMAR is None:
        _GRAMMAR = Grammar()
    return _GRAMMAR


def parse(text: str | bytes, filename: str = "<string>") -> ast.Module:
    """Parse one `.mph` source into a Module; raise CompileError with all diagnostics found."""
    if isinstance(text, bytes):
        text = decode_source(text, filename)
    register(SourceFile(filename, text))
    sink = DiagnosticSink()
    with _LOCK, gc_paused():
        module = _parse_recovering(text, filename, sink)
    if module is not None and not module.classes and not sink.errors:
        sink.error("EP013", "the file defines no class (expected e.g. `model Name ... end Name;`)",
                   Span(filename, 1, 1, 1, 2))
    sink.raise_if_errors()
    assert module is not None
    return module


def parse_file(path: str | Path) -> ast.Module:
    """Read `path` as bytes (so non-UTF-8 and binary input get a located error) and parse it."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CompileError([Diagnostic("EP000", f"cannot read `{path}`: {exc.strerror or exc}")]) from None
    return parse(decode_source(data, str(path)), str(path))


def _too_deep(exc: NestingTooDeep, filename: str) -> Diagnostic:
    """EP018 at the token where the nesting limit was passed."""
    tok = exc.token
    span = Span(filename, tok.line, tok.column, tok.end_line, tok.end_column)
    return Diagnostic("EP018", f"constructs are nested too deeply here (the parser's limit is {exc.depth} "
                      "levels of parentheses, calls, arrays and blocks)", span,
                      (Note("write the expression in steps, with intermediate variables; "
                            "MPH_MAX_NESTING raises the limit"),))


def _parse_recovering(text: str, filename: str, sink: DiagnosticSink) -> ast.Module | None:
    """Parse; on a syntax error record it, repair the text around it and parse again."""
    compiled = grammar()
    seen: set[int] = set()
    for _ in range(MAX_SYNTAX_ERRORS):
        compiled.builder.reset(filename, DiagnosticSink())
        try:
            module = compiled.parse(text)
        except NestingTooDeep as exc:
            sink.diagnostics.append(_too_deep(exc, filename))
            return None
        except UnexpectedInput as exc:
            diagnostic, position, repair = describe_syntax_error(exc, text, filename, compiled)
            if seen and (position <= max(seen) or diagnostic.code == "EP005"):
                return None  # a consequence of the previous repair, not an error of its own
            seen.add(position)
            sink.diagnostics.append(diagnostic)
            text = repair(text)
            if text is None:
                return None
            continue
        sink.diagnostics += compiled.builder.sink.diagnostics
        return module
    return None
