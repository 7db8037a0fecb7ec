"""The message of an exception that is a bug of ours: "internal error, please report", located.

Every problem a model can have is a `CompileError` (or a failed simulation); an exception of
another type reaching the command line is a bug. Its message still tells the user where in the
model the compiler was when it happened: the innermost frame of our code whose local variables
hold a `Span` (or a node, equation or instance carrying one) names the place. Only the
traceback already in hand is read; nothing is instrumented in the stages.
"""

from __future__ import annotations

import types
from pathlib import Path

from . import compiler, lang, runtime
from .lang.diagnostics import _quote, printable
from .lang.source import Span

OUR_FOLDERS = tuple(Path(package.__file__).resolve().parent for package in (compiler, lang, runtime)) + (
    Path(__file__).resolve().parent,)
"""Frames of files in these folders are ours (wherever setuptools' package-dir put them)."""


def internal_error_message(err: BaseException, command: str) -> str:
    """`mph COMMAND: internal error, please report: Type: text` with the model location, if known."""
    text = printable(f"{type(err).__name__}: {err}")
    span = location_of(err.__traceback__)
    where = f" while processing {printable(str(span))}" if span is not None else ""
    lines = [f"mph {command}: internal error, please report: {text}{where} "
             "(rerun with --debug for the traceback)"]
    if span is not None:
        lines += _quote(span)
    return "\n".join(lines)


def located_message(head: str, err: BaseException) -> str:
    """`head`, then `while processing FILE:LINE:COL` and the source line, when the traceback has a place."""
    span = location_of(err.__traceback__)
    if span is None:
        return head
    return "\n".join([f"{head}; while processing {printable(str(span))}"] + _quote(span))


def location_of(trace: types.TracebackType | None) -> Span | None:
    """The span held by the innermost frame of our code that has one, else None."""
    found = None
    while trace is not None:
        frame = trace.tb_frame
        if _is_ours(frame.f_code.co_filename):
            span = _span_in(frame.f_locals)
            found = span if span is not None else found
        trace = trace.tb_next
    return found


def _is_ours(filename: str) -> bool:
    try:
        path = Path(filename).resolve()
    except (OSError, ValueError):
        return False
    return any(path.is_relative_to(folder) for folder in OUR_FOLDERS)


def _span_in(local_vars: dict) -> Span | None:
    """A span among the frame's locals: a Span itself, or the `.span` of a node, equation or instance."""
    for value in reversed(list(local_vars.values())):  # the later locals are the more specific
        if isinstance(value, Span):
            return value
        try:
            span = getattr(value, "span", None) if not isinstance(value, type) else None
        except Exception:  # noqa: BLE001 - a property failing on a half-built object: not a location
            continue
        if isinstance(span, Span):
            return span
    return None
