"""A lean lexer and LALR(1) driver over the tables lark compiles from `grammar.lark`.

lark does the grammar work (terminal definitions, LALR table construction, conflict checks);
this module only *runs* those tables, because lark's general-purpose runtime costs most of the
parse time on large models (see benchmarks/parse_speed.py):

- the lexer is one master regular expression in lark's terminal order (priority, then width),
  with keywords recognised by a dict lookup on names, as lark's "unless" callbacks do;
- the driver is the textbook shift/reduce loop (Aho, Sethi, Ullman, *Compilers*, alg. 4.7) on
  integer-indexed actions; unit reductions `A: B` of `?`-rules only change the state;
- each reduction calls the `AstBuilder` method of its rule (see `build_ast.py`).

Errors are lark's own exception types (`UnexpectedCharacters`, `UnexpectedToken`) so that
`parse_errors.py` describes them.
"""

from __future__ import annotations

import re

from lark import Lark
from lark.exceptions import UnexpectedCharacters, UnexpectedToken
from lark.lexer import PatternStr
from lark.parsers.lalr_analysis import Shift


class Tok:
    """A token: terminal name, text and position (1-based line/col, 0-based offsets, ends exclusive)."""

    __slots__ = ("type", "value", "line", "column", "end_line", "end_column", "start_pos", "end_pos")

    def __init__(self, type_, value, line, column, end_line, end_column, start_pos, end_pos):
        self.type, self.value = type_, value
        self.line, self.column, self.end_line, self.end_column = line, column, end_line, end_column
        self.start_pos, self.end_pos = start_pos, end_pos

    def __repr__(self) -> str:
        return f"Tok({self.type}, {self.value!r}, {self.line}:{self.column})"


class NestingTooDeep(Exception):
    """The parser stack grew past its limit at `token`: constructs nested deeper than any model needs."""

    def __init__(self, token: "Tok", depth: int):
        super().__init__(f"nesting deeper than {depth} at {token.line}:{token.column}")
        self.token, self.depth = token, depth


class Lexer:
    """Tokens of a text, keywords told apart from names, comments and white space skipped."""

    def __init__(self, lark: Lark):
        terminals = sorted(lark.terminals, key=lambda t: (-t.priority, -t.pattern.max_width,
                                                          -len(t.pattern.value), t.name))
        name_re = re.compile(lark.get_terminal("NAME").pattern.to_regexp())
        self.keywords = {t.pattern.value: t.name for t in terminals
                         if isinstance(t.pattern, PatternStr) and name_re.fullmatch(t.pattern.value)}
        kept = [t for t in terminals if t.pattern.value not in self.keywords or not isinstance(t.pattern, PatternStr)]
        alternatives = "|".join(f"(?P<{t.name}>{t.pattern.to_regexp()})" for t in kept)
        # leading blanks are skipped inside the same match: one regex call per token, not two
        self.master = re.compile(f"[ \\t\\r\\n]*(?:{alternatives})")
        self.ignored = set(lark.ignore_tokens)
        self.allowed = {t.name for t in kept}

    def tokens(self, text: str, with_end: bool = True):
        """Yield a `Tok` for every token of `text`, then `$END` if `with_end`.

        Raises UnexpectedCharacters where no terminal matches.
        """
        keywords, ignored = self.keywords, self.ignored
        pos, line, line_start = 0, 1, 0
        last = None
        for m in self.master.finditer(text):  # matches are contiguous unless a character is bad
            kind = m.lastgroup
            start, stop = m.start(kind), m.end()
            if m.start() != pos:
                self._fail(text, pos, line, line_start)
            if start != pos:
                skipped = text.count("\n", pos, start)
                if skipped:
                    line += skipped
                    line_start = text.rfind("\n", pos, start) + 1
            pos = stop
            value = m.group(kind)
            multiline = "\n" in value
            if kind not in ignored:
                if kind == "NAME":
                    kind = keywords.get(value, "NAME")
                if multiline:
                    end_line = line + value.count("\n")
                    end_col = stop - (text.rfind("\n", start, stop) + 1) + 1
                else:
                    end_line, end_col = line, stop - line_start + 1
                last = Tok(kind, value, line, start - line_start + 1, end_line, end_col, start, stop)
                yield last
            if multiline:
                line += value.count("\n")
                line_start = text.rfind("\n", start, stop) + 1
        if pos < len(text):
            self._fail(text, pos, line, line_start)
        if with_end:
            yield end_token(last)

    def _fail(self, text: str, pos: int, line: int, line_start: int):
        """Raise UnexpectedCharacters at the first non-blank character from `pos`."""
        while pos < len(text) and text[pos] in " \t\r\n":
            if text[pos] == "\n":
                line, line_start = line + 1, pos + 1
            pos += 1
        raise UnexpectedCharacters(text, pos, line, pos - line_start + 1, allowed=self.allowed)


class Driver:
    """Runs lark's LALR table for the start symbol `start`, reducing with `builder`'s callbacks."""

    def __init__(self, lark: Lark, callbacks: dict, unit):
        table = lark.parser.parser.parser.parse_table
        self.start_state = table.start_states["start"]
        self.end_state = table.end_states["start"]
        count = max(table.states) + 1
        # per state: terminal -> int (shift to that state) | str (unit reduction to that
        # nonterminal) | (size, nonterminal, callback) (reduction); nonterminal -> next state
        self.actions: list[dict] = [{} for _ in range(count)]
        self.chains: dict[tuple, int] = {}
        """(below, top, lookahead) -> state after the unit reductions there (filled as met)."""
        self.gotos: list[dict] = [{} for _ in range(count)]
        for state, entries in table.states.items():
            for symbol, (action, arg) in entries.items():
                symbol = str(symbol)  # lark's names are Token objects: plain str keys hash and compare in C
                if action is Shift:
                    (self.actions if symbol.isupper() else self.gotos)[state][symbol] = arg
                elif callbacks[arg] is unit:
                    self.actions[state][symbol] = str(arg.origin.name)
                else:
                    self.actions[state][symbol] = (len(arg.expansion), str(arg.origin.name), callbacks[arg])

    def _unit_chain(self, key: tuple) -> int:
        """The state after every unit reduction in a row from `top` over `below` on lookahead `kind`.

        A unit reduction replaces only the top state and leaves `below` in place, so the whole
        chain (one per precedence level an operand passes through) depends on these three only
        and is computed once.
        """
        below, top, kind = key
        entry = self.actions[top].get(kind)
        while type(entry) is str:
            top = self.gotos[below][entry]
            entry = self.actions[top].get(kind)
        return top

    def parse(self, tokens, max_depth: int = 1 << 30):
        """The value of the start symbol for the token stream `tokens`, which ends with `$END`.

        Raises NestingTooDeep when the stack would hold more than `max_depth` states: nesting
        (parentheses, calls, blocks) is what makes every later walk of the tree deep, while long
        flat chains (`a + b + c ...`) are reduced as they come and keep the stack short.
        """
        actions, gotos, end_state, chains = self.actions, self.gotos, self.end_state, self.chains
        states, values = [self.start_state], []
        for tok in tokens:
            kind = tok.type
            while True:
                entry = actions[states[-1]].get(kind)
                if type(entry) is int:
                    states.append(entry)
                    values.append(tok)
                    if len(states) > max_depth:
                        raise NestingTooDeep(tok, max_depth)
                    break
                if type(entry) is str:  # unit reductions of `?rules`: the value stays, only the state moves
                    key = (states[-2], states[-1], kind)
                    final = chains.get(key)
                    if final is None:
                        final = chains[key] = self._unit_chain(key)
                    states[-1] = final
                    continue
                if entry is None:
                    raise UnexpectedToken(tok, set(actions[states[-1]]), state=states[-1])
                size, origin, callback = entry
                if size:
                    children = values[-size:]
                    del states[-size:]
                    del values[-size:]
                else:
                    children = []
                states.append(gotos[states[-1]][origin])
                values.append(callback(children))
                if states[-1] == end_state and kind == "$END":
                    return values[-1]
        raise AssertionError("the LALR table accepted no start symbol")  # unreachable for lark tables


def end_token(last: Tok | None) -> Tok:
    """The `$END` token, placed just after the last real token."""
    if last is None:
        return Tok("$END", "", 1, 1, 1, 2, 0, 0)
    return Tok("$END", "", last.end_line, last.end_column, last.end_line, last.end_column + 1,
               last.end_pos, last.end_pos)
