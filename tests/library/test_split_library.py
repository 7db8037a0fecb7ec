"""scripts/split_library.py: a one-file package and its folder layout define the same classes.

The check is independent of the splitter's own reading: the model flattened against the
one-file package and against the folder it became gives the same flat model text.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from mphlang.compiler.flatten import flatten
from mphlang.lang.parser import parse

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))

import split_library  # noqa: E402

PACKAGE = """// A package to split: its leading comment stays in package.mo.
package Pkg "Parts"
  constant Real k = 2 "A package constant";

  // ------------------------------------------------------------ parts
  // The pin: potential and current.
  connector Pin "Pin"
    Real v;
    flow Real i;
  end Pin;
  model Load "Resistive load to ground"
    Pin p;
    parameter Real R = k "Resistance";
  equation
    p.v = R*p.i;
  end Load;

  // ------------------------------------------------------------ sources
  package Sources "Sources"
    model Constant "Constant potential"
      Pin p;
      parameter Real V = 1;
    equation
      p.v = V;
    end Constant;
  end Sources;
end Pkg;
"""
MODEL = "model M\n  Pkg.Load load;\n  Pkg.Sources.Constant s(V = 3);\nequation\n  connect(s.p, load.p);\nend M;\n"


def test_the_folder_layout_defines_the_same_classes(tmp_path):
    one_file = tmp_path / "one"
    one_file.mkdir()
    (one_file / "Pkg.mo").write_text(PACKAGE)
    reference = _without_locations(flatten(parse(MODEL, "M.mo"), libs=[str(one_file)]).pretty())

    folder = split_library.split(one_file / "Pkg.mo", tmp_path / "split")
    assert (folder / "package.order").read_text().split() == ["Pin", "Load", "Sources"]
    assert (folder / "Sources" / "package.order").read_text().split() == ["Constant"]
    assert (folder / "Pin.mo").read_text().startswith("within Pkg;\n// The pin: potential and current.\n")
    assert (folder / "Sources" / "Constant.mo").read_text().startswith("within Pkg.Sources;\nmodel Constant")
    own = (folder / "package.mo").read_text()
    assert own.startswith("// A package to split") and "constant Real k = 2" in own
    assert "//   parts: Pin, Load" in own and "//   sources: Sources" in own
    assert not (one_file / "Pkg.mo").exists()
    flat = flatten(parse(MODEL, "M.mo"), libs=[str(tmp_path / "split")])
    assert _without_locations(flat.pretty()) == reference and "s.p.v = s.V" in reference


def _without_locations(text: str) -> str:
    """The flat model text without the `at FILE:LINE` of each equation (the files differ)."""
    return re.sub(r" at \S+:\d+", "", text)
