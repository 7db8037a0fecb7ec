"""Plain-language syntax errors: lark's exceptions -> located `Diagnostic`s, plus recovery.

Error codes of the parse stage (`EP`):

| code  | meaning                                                              |
|-------|----------------------------------------------------------------------|
| EP000 | the file cannot be read                                              |
| EP001 | missing `;` (caret just after the token that should be followed by it) |
| EP002 | unbalanced `(` `)` `[` `]` `{` `}`                                   |
| EP003 | `end Name;` does not match the class name                            |
| EP004 | stray (unexpected) token                                             |
| EP005 | unexpected end of file                                               |
| EP006 | operator without an operand                                          |
| EP007 | keyword in the wrong place                                           |
| EP008 | unterminated string                                                  |
| EP009 | unterminated `/* */` comment                                         |
| EP010 | a character that is not part of the language                         |
| EP011 | the file is not valid UTF-8                                          |
| EP012 | the file is binary (contains a NUL byte)                             |
| EP013 | the file defines no class                                            |
| EP014 | a Modelica construct outside the .mph subset (`replaceable`, `redeclare`, `inner`, `outer`, `stream`, `expandable`, `external`, `operator`, `enumeration(:)`, conditional components) |
| EP015 | two variability or two causality prefixes on one declaration         |
| EP016 | chained non-associative operator (`a^b^c`, `a < b < c`)              |
| EP017 | positional argument after a named one                                |
| EP018 | constructs nested deeper than the parser's limit (`lang/limits.py`)    |
| EP019 | a number literal too large for a Real                                 |

Recovery: after an error the caller repairs the text (inserts the missing `;`, or blanks the
statement around the error up to the next `;`, keeping line breaks so positions stay valid) and
parses again, so one run reports every independent error.
"""

from __future__ import annotations

import re
from typing import Callable

from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken
from lark.lexer import PatternStr

from .diagnostics import CompileError, Diagnostic, Note
from .engine import Tok as Token
from .engine import end_token
from .source import SourceFile, Span, register

UNSUPPORTED_WORDS = ("replaceable", "redeclare", "inner", "outer", "stream", "expandable", "external",
                     "constrainedby", "operator", "pure", "impure")
OPENERS = {"LPAR": "RPAR", "LSQB": "RSQB", "LBRACE": "RBRACE"}
CLOSERS = {close: open_ for open_, close in OPENERS.items()}
INFIX = {"STAR", "SLASH", "DOTSTAR", "DOTSLASH", "CARET", "DOTCARET", "LT", "LE", "GT", "GE", "EQEQ", "NE",
         "AND", "OR"}
PREFIX_OR_INFIX = {"PLUS", "MINUS", "DOTPLUS", "DOTMINUS", "NOT"}
OPERAND_START = {"NAME", "NUMBER", "STRING", "TRUE", "FALSE", "LPAR", "LSQB", "LBRACE", "DOT", "SUBSCRIPT_END"}
CLOSING_WORDS = {"END", "EQUATION", "ALGORITHM", "INITIAL_EQUATION", "INITIAL_ALGORITHM", "PROTECTED", "PUBLIC",
                 "ELSE", "ELSEIF", "ELSEWHEN"}
"""Keywords that may follow a statement on the same line, so a missing `;` before them is likely."""
DECLARATION_WORDS = {"PARAMETER", "CONSTANT", "DISCRETE", "INPUT", "OUTPUT", "FLOW", "FINAL", "EXTENDS",
                     "IMPORT"}
BLOCK_WORDS = {"IF", "FOR", "WHEN", "WHILE"}
"""Words that close a block after `end` (besides a class name)."""
RELATIONS = {"LT", "LE", "GT", "GE", "EQEQ", "NE"}
TERMINAL_WORDS = {"NAME": "a name", "NUMBER": "a number", "STRING": "a string", "SUBSCRIPT_END": "`end`",
                  "INITIAL_EQUATION": "`initial equation`", "INITIAL_ALGORITHM": "`initial algorithm`",
                  "$END": "the end of the file"}

Repair = Callable[[str], "str | None"]


# ---------------------------------------------------------------- decoding


def decode_source(data: bytes, filename: str) -> str:
    """UTF-8 text of `data` (a BOM is dropped); EP012 for binary data, EP011 for other encodings."""
    if b"\x00" in data:
        offset = data.index(b"\x00")
        raise CompileError([Diagnostic("EP012", "this is a binary file (it contains a NUL byte), not .mph text",
                                       _byte_span(data, offset, filename))])
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        bad = data[exc.start: exc.end].hex(" ")
        raise CompileError([Diagnostic("EP011", f"the file is not valid UTF-8 (byte {bad}); save it as UTF-8",
                                       _byte_span(data, exc.start, filename))]) from None


def _byte_span(data: bytes, offset: int, filename: str) -> Span:
    """The span of the byte at `offset`; registers a lossy decoding so the line can be quoted."""
    text = data.decode("utf-8", errors="replace").replace("\x00", " ")
    register(SourceFile(filename, text))
    line = data.count(b"\n", 0, offset) + 1
    line_start = data.rfind(b"\n", 0, offset) + 1
    col = len(data[line_start:offset].decode("utf-8", errors="replace")) + 1
    return Span(filename, line, col, line, col + 1)


# ---------------------------------------------------------------- classification


def describe_syntax_error(exc: UnexpectedInput, text: str, filename: str,
                          grammar) -> tuple[Diagnostic, int, Repair]:
    """The diagnostic for `exc`, the character offset it is at, and how to repair the text to go on."""
    if isinstance(exc, UnexpectedCharacters):
        return _bad_character(exc, text, filename)
    assert isinstance(exc, UnexpectedToken)
    comment = _unterminated_comment(text, exc.token.start_pos if exc.token.type != "$END" else len(text))
    if comment is not None:
        line = text.count("\n", 0, comment) + 1
        col = comment - (text.rfind("\n", 0, comment) + 1) + 1
        return (Diagnostic("EP009", "unterminated comment: `/*` is never closed by `*/`",
                           Span(filename, line, col, line, col + 2)), comment, _stop)
    token = exc.token
    if token.type == "$END":
        token = _end_token(grammar, text)
    context = _Context(grammar, text, filename, token, set(exc.expected))
    return context.describe()


_COMMENTS_AND_STRINGS = re.compile(r'"(?:[^"\\]|\\.)*"|//[^\n]*|/\*.*?\*/|(/\*)', re.S)


def _unterminated_comment(text: str, before: int) -> int | None:
    """Offset of a `/*` with no `*/` that starts before offset `before`, if any."""
    for match in _COMMENTS_AND_STRINGS.finditer(text, 0):
        if match.start() > before:
            return None
        if match.group(1):
            return match.start()
    return None


def _end_token(grammar, text: str) -> Token:
    """A `$END` token placed just after the last real token (so the caret follows it)."""
    tokens = _tokens_before(grammar, text, len(text))
    return end_token(tokens[-1] if tokens else None)


def _bad_character(exc: UnexpectedCharacters, text: str, filename: str) -> tuple[Diagnostic, int, Repair]:
    pos = exc.pos_in_stream
    span = Span(filename, exc.line, exc.column, exc.line, exc.column + 1)
    char = text[pos] if pos < len(text) else ""
    if char == '"':
        return Diagnostic("EP008", "unterminated string: the `\"` here is never closed", span), pos, _stop
    if text.startswith("/*", pos):
        span = Span(filename, exc.line, exc.column, exc.line, exc.column + 2)
        return Diagnostic("EP009", "unterminated comment: `/*` is never closed by `*/`", span), pos, _stop
    shown = char if char.isprintable() else f"U+{ord(char):04X}"
    message = f"the character `{shown}` is not part of the language"
    if char == "'":
        message = "unterminated quoted name: the `'` here is never closed"
    return Diagnostic("EP010", message, span), pos, lambda t: _blank_statement(t, t.rfind(";", 0, pos) + 1, pos)


def _stop(text: str) -> None:
    """Repair that gives up: the rest of the file cannot be read reliably."""
    return None


class _Context:
    """An unexpected token with what came before it: decides which plain message fits."""

    def __init__(self, grammar, text: str, filename: str, token: Token, expected: set[str]):
        self.grammar, self.text, self.filename = grammar, text, filename
        self.token, self.expected = token, expected
        self.before = _tokens_before(grammar, text, token.start_pos)
        self.prev = self.before[-1] if self.before else None

    def span(self, token: Token) -> Span:
        return Span(self.filename, token.line, token.column, token.end_line or token.line,
                    token.end_column or token.column + 1)

    def show(self, token: Token) -> str:
        return "the end of the file" if token.type == "$END" else f"`{token.value}`"

    def describe(self) -> tuple[Diagnostic, int, Repair]:
        pos = self.token.start_pos
        start = _statement_start(self.before)
        blank: Repair = lambda t: _blank_statement(t, start, pos)  # noqa: E731
        for check in (self._unsupported, self._brackets, self._end_of_file, self._end_clause, self._assignment,
                      self._chained, self._operator, self._semicolon, self._no_class, self._keyword):
            found = check()
            if found is not None:
                diagnostic, repair = found
                return diagnostic, pos, repair or blank
        return self._stray(), pos, blank

    def _unsupported(self):
        word = self.token.value if isinstance(self.token.value, str) else ""
        if word not in UNSUPPORTED_WORDS:
            return None
        if word in ("pure", "impure") and not self.text[self.token.end_pos:].lstrip().startswith("function"):
            return None  # just a name here
        return Diagnostic("EP014", f"`{word}` is not supported by mphlang (Modelica feature outside the .mph subset)",
                          self.span(self.token)), None

    def _open_brackets(self) -> list[Token]:
        stack: list[Token] = []
        for tok in self.before:
            if tok.type in OPENERS:
                stack.append(tok)
            elif tok.type in CLOSERS and stack and stack[-1].type == CLOSERS[tok.type]:
                stack.pop()
        return stack

    def _brackets(self):
        stack = self._open_brackets()
        tok = self.token
        if tok.type in CLOSERS:
            if not stack:
                return Diagnostic("EP002", f"unbalanced `{tok.value}`: there is no matching opening bracket",
                                  self.span(tok)), None
            if stack[-1].type != CLOSERS[tok.type]:
                opener = stack[-1]
                return Diagnostic("EP002", f"unbalanced brackets: `{tok.value}` does not close `{opener.value}`",
                                  self.span(tok), (Note(f"`{opener.value}` opened here", self.span(opener)),)), None
            return None
        if stack and (tok.type in ("SEMICOLON", "$END") or _is_keyword(self.grammar, tok)):
            opener = stack[-1]
            closer = {"LPAR": ")", "LSQB": "]", "LBRACE": "}"}[opener.type]
            return Diagnostic("EP002", f"unbalanced brackets: `{opener.value}` is not closed (missing `{closer}`)"
                              f" before {self.show(tok)}", self.span(tok),
                              (Note(f"`{opener.value}` opened here", self.span(opener)),)), \
                (_stop if tok.type == "$END" else None)
        return None

    def _end_of_file(self):
        if self.token.type != "$END":
            return None
        if "SEMICOLON" in self.expected and self.prev is not None:
            prev = self.prev
            span = Span(self.filename, prev.end_line, prev.end_column, prev.end_line, prev.end_column + 1)
            return Diagnostic("EP001", f"missing `;` after {self.show(prev)}", span), _stop
        unclosed = _unclosed_class(self.before)
        if unclosed is None:
            return Diagnostic("EP005", f"unexpected end of file: expected {self._expected_text()}",
                              self.span(self.token)), _stop
        return Diagnostic("EP005", f"unexpected end of file: `{unclosed.value}` is not closed by"
                          f" `end {unclosed.value};`", self.span(self.token),
                          (Note(f"`{unclosed.value}` starts here", self.span(unclosed)),)), _stop

    def _operator(self):
        prev, tok = self.prev, self.token
        after_operator = prev is not None and prev.type in INFIX | PREFIX_OR_INFIX
        if after_operator and tok.type in PREFIX_OR_INFIX:
            return Diagnostic("EP006", f"`{tok.value}` cannot follow `{prev.value}` directly: put the operand in"
                              f" parentheses, e.g. `{prev.value} ({tok.value}x)`", self.span(tok)), None
        if after_operator and tok.type == "IF":
            return Diagnostic("EP006", "an if-expression used as an operand must be in parentheses:"
                              " `(if c then a else b)`", self.span(tok)), None
        if tok.type in INFIX and "NAME" in self.expected:
            return Diagnostic("EP006", f"operator `{tok.value}` has no operand before it", self.span(tok)), None
        if prev is not None and prev.value in ("=", ":=") and tok.type not in OPERAND_START | PREFIX_OR_INFIX:
            return Diagnostic("EP006", f"`{prev.value}` has no expression after it", self.span(prev)), None
        if after_operator and tok.type not in OPERAND_START:
            return Diagnostic("EP006", f"operator `{prev.value}` has no operand after it", self.span(prev)), None
        return None

    def _end_clause(self):
        """Errors right after `end`: a block closed by the wrong word, or a class end without its name."""
        prev, tok = self.prev, self.token
        if prev is None or prev.type != "END":
            return None
        closers = sorted(w.lower() for w in self.expected & BLOCK_WORDS)
        if closers and tok.type == "NAME":
            word = closers[0]
            at = prev.start_pos
            return Diagnostic("EP003", f"the `{word}` block is not closed: `end {word};` is missing before"
                              f" `end {tok.value}`", self.span(prev)), \
                (lambda t: t[:at] + f"end {word}; " + t[at:])
        if closers and tok.type in BLOCK_WORDS:
            word = closers[0]
            start, stop = tok.start_pos, tok.end_pos
            return Diagnostic("EP003", f"`end {tok.value}` does not close the open `{word}`: write `end {word}`",
                              self.span(tok)), (lambda t: t[:start] + word + t[stop:])
        if self.expected == {"NAME"}:
            unclosed = _unclosed_class(self.before[:-1])
            name = unclosed.value if unclosed is not None else "Name"
            if tok.type in BLOCK_WORDS:
                message = f"`end {tok.value}` without an open `{tok.value}` (the class needs `end {name};`)"
            else:
                message = f"`end` must repeat the class name: write `end {name};`"
            return Diagnostic("EP003", message, self.span(tok)), None
        return None

    def _assignment(self):
        """`:=` in an equation or `=` in an algorithm."""
        tok = self.token
        expected = {_terminal_text(self.grammar, name) for name in self.expected}
        start, stop = tok.start_pos, tok.end_pos
        if tok.value == ":=" and "`=`" in expected:
            return Diagnostic("EP004", "`:=` assigns in algorithm sections; an equation uses `=`",
                              self.span(tok)), (lambda t: t[:start] + "= " + t[stop:])
        if tok.value == "=" and "`:=`" in expected:
            return Diagnostic("EP004", "an algorithm assigns with `:=`; `=` is for equations",
                              self.span(tok)), (lambda t: t[:start] + ":=" + t[stop:])
        return None

    def _no_class(self):
        """A declaration or statement at the top of the file, outside any class."""
        if "MODEL" not in self.expected or "NAME" in self.expected or _unclosed_class(self.before):
            return None
        return Diagnostic("EP004", f"expected a class definition (`model`, `package`, `function`, ...),"
                          f" found {self.show(self.token)}", self.span(self.token)), None

    def _chained(self):
        tok = self.token
        if tok.type in self.expected or "NAME" in self.expected:
            return None
        if tok.type in ("CARET", "DOTCARET"):
            return Diagnostic("EP016", f"`{tok.value}` is not associative: write `(a{tok.value}b){tok.value}c`"
                              f" or `a{tok.value}(b{tok.value}c)`", self.span(tok)), None
        if tok.type in RELATIONS:
            return Diagnostic("EP016", "comparisons cannot be chained: combine them with `and`",
                              self.span(tok)), None
        return None

    def _semicolon(self):
        prev, tok = self.prev, self.token
        if "SEMICOLON" not in self.expected or prev is None:
            return None
        if tok.line == prev.end_line and tok.type not in CLOSING_WORDS:
            return None
        span = Span(self.filename, prev.end_line, prev.end_column, prev.end_line, prev.end_column + 1)
        end = prev.end_pos
        return Diagnostic("EP001", f"missing `;` after {self.show(prev)}", span), \
            (lambda t: t[:end] + ";" + t[end:])

    def _keyword(self):
        tok = self.token
        if not _is_keyword(self.grammar, tok):
            return None
        notes: tuple[Note, ...] = ()
        section = self._current_section()
        if tok.type in DECLARATION_WORDS and section is not None:
            notes = (Note(f"declarations go before the `{section.value}` section, or in a `public` or"
                          " `protected` section", self.span(section)),)
        elif "NAME" in self.expected and self.prev is not None and self.prev.type in ("NAME", "COMMA", "DOT"):
            notes = (Note(f"`{tok.value}` is a reserved word and cannot be used as a name"),)
        return Diagnostic("EP007", f"keyword `{tok.value}` cannot appear here; expected {self._expected_text()}",
                          self.span(tok), notes), None

    def _current_section(self) -> Token | None:
        """The `equation`/`algorithm` keyword of the section the error is in, if it is one."""
        for tok in reversed(self.before):
            if tok.type in ("EQUATION", "ALGORITHM", "INITIAL_EQUATION", "INITIAL_ALGORITHM"):
                return tok
            if tok.type in ("PUBLIC", "PROTECTED") or tok.type in RESTRICTION_WORDS:
                return None
        return None

    def _stray(self) -> Diagnostic:
        return Diagnostic("EP004", f"unexpected {self.show(self.token)}; expected {self._expected_text()}",
                          self.span(self.token))

    def _expected_text(self) -> str:
        words = sorted({_terminal_text(self.grammar, name) for name in self.expected})
        if len(words) > 6:
            return ", ".join(words[:5]) + f" or one of {len(words) - 5} more"
        return " or ".join(words) if len(words) <= 2 else ", ".join(words[:-1]) + " or " + words[-1]


def _unclosed_class(tokens: list[Token]) -> Token | None:
    """The name token of the innermost long class opened in `tokens` and not closed by `end Name`."""
    open_classes: list[Token] = []
    for k in range(len(tokens) - 1):
        tok, following = tokens[k], tokens[k + 1]
        if tok.type in RESTRICTION_WORDS and following.type == "NAME":
            is_short = k + 2 < len(tokens) and tokens[k + 2].type == "EQUAL"
            if not is_short:
                open_classes.append(following)
        elif tok.type == "END" and following.type == "NAME" and open_classes:
            open_classes.pop()
    return open_classes[-1] if open_classes else None


def _terminal_text(grammar, name: str) -> str:
    if name in TERMINAL_WORDS:
        return TERMINAL_WORDS[name]
    try:
        pattern = grammar.lark.get_terminal(name).pattern
    except KeyError:
        return name
    return f"`{pattern.value}`" if isinstance(pattern, PatternStr) else name.lower()


def _is_keyword(grammar, token: Token) -> bool:
    """True for reserved words (`end`, `model`, `then`, ...) but not names."""
    if token.type in ("NAME", "$END", "SUBSCRIPT_END"):
        return token.type == "SUBSCRIPT_END"
    value = token.value
    return isinstance(value, str) and value.isidentifier() and not token.type.startswith("__")


def _tokens_before(grammar, text: str, position: int) -> list[Token]:
    """Tokens of `text` that start before `position`."""
    tokens: list[Token] = []
    try:
        for tok in grammar.lexer.tokens(text[:position], with_end=False):
            tokens.append(tok)
    except UnexpectedInput:
        pass
    return tokens


# ---------------------------------------------------------------- recovery


STATEMENT_BOUNDARIES = {"SEMICOLON", "EQUATION", "ALGORITHM", "INITIAL_EQUATION", "INITIAL_ALGORITHM",
                       "PROTECTED", "PUBLIC", "THEN", "ELSE", "LOOP"}
RESTRICTION_WORDS = {"CLASS", "MODEL", "BLOCK", "CONNECTOR", "RECORD", "TYPE", "PACKAGE", "FUNCTION"}


def _statement_start(before: list[Token]) -> int:
    """Offset where the statement holding the error starts: after the last `;`, section keyword or class head."""
    for k in range(len(before) - 1, -1, -1):
        tok = before[k]
        if tok.type in STATEMENT_BOUNDARIES:
            return tok.end_pos
        if tok.type == "NAME" and k > 0 and before[k - 1].type in RESTRICTION_WORDS:
            end = tok.end_pos
            for later in before[k + 1:]:
                if later.type != "STRING":
                    break
                end = later.end_pos
            return end
    return 0


def _blank_statement(text: str, start: int, position: int) -> str | None:
    """`text` with `start` up to the first `;` from `position` on blanked out (line breaks kept)."""
    end = text.find(";", position)
    if end < 0:
        return None
    chunk = text[start: end + 1]
    return text[:start] + "".join(c if c in "\r\n" else " " for c in chunk) + text[end + 1:]
