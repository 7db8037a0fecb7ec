"""benchmarks/compliance.py on a tiny suite in the Modelica Compliance layout, written here.

Three tests: one that should pass and does, one that should fail and is refused (a record with
an input, MLS §4.6), one that should fail at run time (a failing assert); plus one that hangs
past the time limit. The table must count each where it belongs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import compliance  # noqa: E402

CASE = """within ModelicaCompliance.{chapter};
model {name}
  extends Icons.TestCase;
{body}
  annotation(__ModelicaAssociation(TestCase(shouldPass = {expect}, section = {{"4.6"}})),
             experiment(StopTime = 0.01));
end {name};
"""
TESTS = {
    ("Classes", "Decay", "true"): "  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;",
    ("Classes", "RecordInput", "false"): "  record R\n    input Real x = 1;\n  end R;\n  R r;",
    ("Equations", "FailingAssert", "false"): "  Real x = time;\nequation\n  assert(x > 1, \"x is small\");",
    ("Equations", "Hangs", "true"): "  Real x;\nequation\n  x = 1;",
}


def write_suite(root: Path) -> Path:
    suite = root / "ModelicaCompliance"
    suite.mkdir(parents=True)
    (suite / "package.mo").write_text("package ModelicaCompliance\nend ModelicaCompliance;\n")
    (suite / "Icons.mo").write_text("within ModelicaCompliance;\npackage Icons\n  model TestCase\n"
                                    "  end TestCase;\nend Icons;\n")
    for (chapter, name, expect), body in TESTS.items():
        folder = suite / chapter
        if not folder.is_dir():
            folder.mkdir()
            (folder / "package.mo").write_text(f"within ModelicaCompliance;\npackage {chapter}\nend {chapter};\n")
        (folder / f"{name}.mo").write_text(CASE.format(chapter=chapter, name=name, expect=expect, body=body))
    return root


def test_outcomes_are_counted_per_chapter(tmp_path, capsys):
    root = write_suite(tmp_path / "checkout")
    out = tmp_path / "out.json"
    assert compliance.main([str(root), "--jobs", "1", "--quiet", "--json", str(out), "--only", "Classes",
                            "--only", "Equations/FailingAssert"]) == 0
    outcomes = {o["test"]["name"].rsplit(".", 1)[-1]: o["outcome"] for o in json.loads(out.read_text())}
    assert outcomes == {"Decay": "pass", "RecordInput": "refused", "FailingAssert": "refused"}
    text = capsys.readouterr().out
    assert "| Classes | 1 | 1 | 0 | 0 | 0 | 0 | 1 | 1 | 0 | 0 | 0 |" in text
    assert "| Equations | 0 | 0 | 0 | 0 | 0 | 0 | 1 | 1 | 0 | 0 | 0 |" in text


def test_a_test_over_the_time_limit_is_an_error(tmp_path, monkeypatch, capsys):
    root = write_suite(tmp_path / "checkout")
    monkeypatch.setattr(compliance, "run_test", _slow_on_hangs(compliance.run_test))
    assert compliance.main([str(root), "--jobs", "1", "--timeout", "2", "--only", "Equations/Hangs"]) == 0
    text = capsys.readouterr().out
    assert "| Equations | 1 | 0 | 0 | 0 | 0 | 1 | 0 | 0 | 0 | 0 | 0 |" in text and "over the 2 s limit" not in text


def _slow_on_hangs(run):
    """`run_test`, but the test named Hangs sleeps past any limit (a stand-in for a compiler that hangs)."""
    def slow(test):
        if test.name.endswith(".Hangs"):
            import time

            time.sleep(600)
        return run(test)
    return slow
