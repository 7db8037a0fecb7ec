"""Located, plain-language diagnostics shared by every stage.

Format (one diagnostic)::

    file:line:col: error[EP001]: expected ';' after the declaration
       12 |   Real x
          |         ^
    note: ...

Error codes by stage: `EP` parse, `EN` names, `EI` instantiate/modifiers,
`EF` flatten/connect, `ES` structure, `EC` codegen, `ER` runtime. The `EP`
codes are tabled in the docstring of `lang/parse_errors.py`. Early
stages collect diagnostics and raise them together in one `CompileError`;
late stages raise at the first.
"""

from __future__ import annotations

import unicodedata
from dataclasses import dataclass, field

from .source import Span, lookup


@dataclass(frozen=True)
class Note:
    """A secondary message, optionally pointing somewhere else."""

    message: str
    span: Span | None = None


@dataclass(frozen=True)
class Diagnostic:
    """One problem found in a model."""

    code: str
    """Stage-prefixed code, e.g. `EP001`."""
    message: str
    """Plain-language message, no trailing period."""
    span: Span | None = None
    """Where it is; None for problems without a location."""
    notes: tuple[Note, ...] = ()
    """Further explanation, other locations involved, hints."""
    severity: str = "error"
    """`error` or `warning`."""

    def render(self) -> str:
        """The diagnostic as the user sees it: header, source line, caret, notes."""
        where = f"{printable(str(self.span))}: " if self.span else ""
        lines = [f"{where}{self.severity}[{self.code}]: {printable(self.message)}"]
        lines += _quote(self.span)
        for note in self.notes:
            prefix = f"{printable(str(note.span))}: " if note.span else ""
            lines.append(f"{prefix}note: {printable(note.message)}")
            lines += _quote(note.span)
        return "\n".join(lines)


def printable(text: str) -> str:
    """`text` with control and format characters shown as escapes (`\\x1b`, `\\u202e`), tabs kept.

    Model files and the names in them are data: an escape sequence in a comment or a string
    must not clear, recolour or reorder the user's terminal when a diagnostic quotes it.
    Newlines are escaped too, so a quoted name never forges a line of its own.
    """
    if text.isprintable():
        return text
    return "".join(_escaped(char) for char in text)


def _escaped(char: str) -> str:
    if char == "\t" or unicodedata.category(char) not in ("Cc", "Cf", "Zl", "Zp"):
        return char
    code = ord(char)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def _quote(span: Span | None) -> list[str]:
    """The source line of `span` with a caret run under the region."""
    if span is None:
        return []
    source = lookup(span.file)
    if source is None:
        return []
    text = source.line(span.line)
    if not text and span.line > len(source.lines):
        return []
    end = span.end_col if span.end_line == span.line else len(text) + 1
    gutter = f"{span.line:>5} | "
    pad = " " * (len(gutter) - 2) + "| "
    caret_col = _display_col(text, span.col)
    width = max(1, _display_col(text, end) - caret_col)
    shown, caret_col, width = _window(printable(text).expandtabs(4), caret_col, width)
    return [gutter + shown, pad + " " * caret_col + "^" * width]


QUOTE_WIDTH = 160
"""Characters of a source line shown around the caret (a generated one-line model can be megabytes)."""


def _window(line: str, caret_col: int, width: int) -> tuple[str, int, int]:
    """(the part of `line` shown, caret column in it, caret width): the whole line when it is short."""
    if len(line) <= QUOTE_WIDTH:
        return line, caret_col, width
    start = max(0, min(caret_col - QUOTE_WIDTH // 4, len(line) - QUOTE_WIDTH))
    shown = line[start:start + QUOTE_WIDTH]
    prefix = "..." if start else ""
    suffix = "..." if start + QUOTE_WIDTH < len(line) else ""
    caret = caret_col - start + len(prefix)
    return prefix + shown + suffix, caret, max(1, min(width, len(prefix) + len(shown) - caret))


def _display_col(text: str, col: int) -> int:
    """0-based display column of 1-based `col`: tabs expanded to 4, control characters escaped."""
    return len(printable(text[: col - 1]).expandtabs(4))


@dataclass
class CompileError(Exception):
    """One or more diagnostics that stop compilation."""

    diagnostics: list[Diagnostic] = field(default_factory=list)

    def __str__(self) -> str:
        return "\n".join(d.render() for d in self.diagnostics)


class DiagnosticSink:
    """Collects diagnostics of an early stage, to raise them together."""

    def __init__(self) -> None:
        self.diagnostics: list[Diagnostic] = []

    def error(self, code: str, message: str, span: Span | None = None, *notes: Note) -> None:
        """Record an error."""
        self.diagnostics.append(Diagnostic(code, message, span, tuple(notes)))

    def warning(self, code: str, message: str, span: Span | None = None, *notes: Note) -> None:
        """Record a warning (never stops compilation)."""
        self.diagnostics.append(Diagnostic(code, message, span, tuple(notes), "warning"))

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if d.severity == "error"]

    def raise_if_errors(self) -> None:
        """Raise all collected errors (sorted by location) as one CompileError."""
        if self.errors:
            raise CompileError(sorted(self.errors, key=_location_key))


def _location_key(diag: Diagnostic) -> tuple:
    span = diag.span
    return (span.file, span.line, span.col) if span else ("", 0, 0)


def error(code: str, message: str, span: Span | None = None, *notes: Note) -> CompileError:
    """A CompileError holding one diagnostic (for late stages: `raise error(...)`)."""
    return CompileError([Diagnostic(code, message, span, tuple(notes))])
