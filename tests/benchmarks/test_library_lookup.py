"""benchmarks/library_lookup.py on a small generated library: the model reads the same few files
whatever the library's size (lazy loading), and the check succeeds. Never a timed pass/fail."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import library_lookup  # noqa: E402


def test_the_files_read_do_not_grow_with_the_library():
    small = library_lookup.measure(classes=20, packages=2, repeat=1)
    large = library_lookup.measure(classes=200, packages=10, repeat=1)
    # Lib, Interfaces, the chosen component's package and file, Examples and its four files
    assert small["files_read"] == large["files_read"] == 9
    assert large["files"] > 200 and large["equations"] == small["equations"] > 0
