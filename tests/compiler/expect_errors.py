"""The one runner logic of `// expect-error CODE` and `// expect-warning CODE` fixtures (jlox
style), shared by the stages' tests."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Callable

from mphlang.lang.diagnostics import CompileError


def expected_errors(path: Path, codes: str, kind: str = "error") -> set[tuple[str, int]]:
    """(code, line) of every `// expect-error CODE` marker in `path` (`// expect-warning CODE`
    with `kind="warning"`); `codes` is a regex like `ES\\d{3}`."""
    marker = re.compile(rf"//\s*expect-{kind}\s+({codes})")
    marks = set()
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        marks |= {(code, number) for code in marker.findall(line)}
    return marks


def located_errors(run: Callable[[Path], object], path: Path) -> tuple[set[tuple[str, int]], str]:
    """(code, line) of the errors `run(path)` raises that are located in `path`, and their text."""
    try:
        run(path)
    except CompileError as err:
        here = {(d.code, d.span.line) for d in err.diagnostics
                if d.span is not None and Path(d.span.file).name == path.name}
        return here, str(err)
    return set(), "(no error)"


def printed_diagnostics(text: str, path: Path, kind: str = "error") -> set[tuple[str, int]]:
    """(code, line) of each `FILE:LINE:COL: error[CODE]` (or `warning[CODE]`) heading that `mph`
    printed in `text` and that is located in `path`."""
    heading = re.compile(rf"^(.*?):(\d+):\d+: {kind}\[([A-Z]+\d+)\]", re.MULTILINE)
    return {(code, int(line)) for file, line, code in heading.findall(text) if Path(file).name == path.name}
