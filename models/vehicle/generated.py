"""The generated sections of Car.mph: text between a `// BEGIN generated:NAME` and a `// END` line,
rewritten by the script that draws it (road.py: the road harmonics, damper_map.py: the damper map)."""

from __future__ import annotations

import re


def replace_section(text: str, new: str, begin: str, end: str) -> str:
    """`text` with its section from the line `begin` to the line `end` replaced by `new`."""
    pattern = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.S)
    if not pattern.search(text):
        raise ValueError(f"no `{begin.strip()}` ... `{end.strip()}` section")
    return pattern.sub(lambda _: new, text, count=1)
