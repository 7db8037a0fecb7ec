"""Libraries stored as folders (MLS §13.4): package.mo, one class per file, within, package.order.

Each test writes a small library into `tmp_path`. The physics check simulates an RC discharge
built from the library's parts and compares with v(t) = exp(-t/(R*C)).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import mphlang
from mphlang.compiler.flatten import flatten
from mphlang.compiler.lookup import ClassWorld
from mphlang.lang.diagnostics import CompileError
from mphlang.lang.parser import parse, parse_file

FILES = {
    "Lib/package.mo": 'package Lib "A folder library"\n  constant Real unit_scale = 1;\nend Lib;\n',
    "Lib/package.order": "Interfaces\nComponents\nExamples\n",
    "Lib/Interfaces.mo": """within Lib;
package Interfaces
  connector Pin
    Real v;
    flow Real i;
  end Pin;
  partial model OnePort
    Pin p, n;
    Real v, i;
  equation
    v = p.v - n.v;
    0 = p.i + n.i;
    i = p.i;
  end OnePort;
end Interfaces;
""",
    "Lib/Components/package.mo": "within Lib;\npackage Components\nend Components;\n",
    "Lib/Components/package.order": "Resistor\nCapacitor\nGround\n",
    "Lib/Components/Resistor.mo": """within Lib.Components;
model Resistor
  extends Interfaces.OnePort;
  parameter Real R = 1;
equation
  v = R * i * unit_scale;
end Resistor;
""",
    "Lib/Components/Capacitor.mo": """within Lib.Components;
model Capacitor
  extends Lib.Interfaces.OnePort;
  parameter Real C = 1;
equation
  i = C * der(v);
end Capacitor;
""",
    "Lib/Components/Ground.mo": """within Lib.Components;
model Ground
  Lib.Interfaces.Pin p;
equation
  p.v = 0;
end Ground;
""",
    "Lib/Components/Broken.mo": "within Lib.Components;\nmodel Broken this is not Modelica at all\n",
    "Lib/Examples/package.mo": "within Lib;\npackage Examples\nend Examples;\n",
    "Lib/Examples/RC.mo": """within Lib.Examples;
model RC "RC discharge: v = exp(-t/(R*C))"
  import Lib.Components.{Resistor, Capacitor};
  Resistor r(R = 2);
  Capacitor c(C = 0.5, v(start = 1, fixed = true));
  Components.Ground ground;
equation
  connect(r.p, c.p);
  connect(r.n, c.n);
  connect(c.n, ground.p);
  annotation(experiment(StopTime = 1));
end RC;
""",
}


def write_library(root: Path, files: dict[str, str] = FILES) -> Path:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> Path:
    return write_library(tmp_path_factory.mktemp("libs"))


def errors_of(action) -> list:
    with pytest.raises(CompileError) as info:
        action()
    return info.value.diagnostics


def test_a_model_of_a_folder_library_flattens_by_full_name(library):
    flat = flatten([], "Lib.Examples.RC", libs=[str(library)])
    assert flat.name == "Lib.Examples.RC"
    assert {"r.v", "c.v", "ground.p.v", "r.R", "c.C"} <= set(flat.variables)


def test_only_the_files_on_the_path_to_the_used_classes_are_read(library):
    """The broken sibling file is never parsed, nor anything outside Lib's used packages."""
    flat = flatten([], "Lib.Examples.RC", libs=[str(library)])
    read = {Path(p).relative_to(library).as_posix() for p in flat.sources.files}
    assert read == {"Lib/package.mo", "Lib/Interfaces.mo", "Lib/Components/package.mo",
                    "Lib/Components/Resistor.mo", "Lib/Components/Capacitor.mo", "Lib/Components/Ground.mo",
                    "Lib/Examples/package.mo", "Lib/Examples/RC.mo"}


def test_a_file_with_within_finds_its_library_root_itself(library):
    model = mphlang.load(library / "Lib" / "Examples" / "RC.mo")
    assert model.flat.name == "Lib.Examples.RC"


def test_rc_discharge_from_library_parts_matches_the_exponential(library, tmp_path, monkeypatch):
    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path / "cache"))
    result = mphlang.load(None, "Lib.Examples.RC", libs=[str(library)]).simulate(rtol=1e-8, points=11)
    tau = 2 * 0.5
    exact = [math.exp(-t / tau) for t in result.t]
    assert max(abs(a - b) for a, b in zip(result["c.v"], exact)) < 1e-5


def test_a_library_folder_as_the_file_with_a_relative_or_full_model_name(library):
    for name in ("Lib.Examples.RC", "Examples.RC"):
        assert mphlang.load(library / "Lib", name).flat.name == "Lib.Examples.RC"


def test_modelicapath_and_mphpath_are_library_roots(library, monkeypatch):
    for variable in ("MODELICAPATH", "MPHPATH"):
        monkeypatch.delenv("MODELICAPATH", raising=False)
        monkeypatch.delenv("MPHPATH", raising=False)
        monkeypatch.setenv(variable, str(library))
        assert flatten([], "Lib.Examples.RC").name == "Lib.Examples.RC"


def test_package_order_orders_the_members(library):
    world = ClassWorld([], [str(library)])
    components = world.resolve_class(("Lib", "Components"), None)
    assert world.member_names(components) == ["Resistor", "Capacitor", "Ground", "Broken"]
    assert world.member_names(world.resolve_class(("Lib",), None))[:4] == [
        "unit_scale", "Interfaces", "Components", "Examples"]


def test_an_unknown_class_of_a_folder_is_located_and_suggests_the_files(library):
    text = "model M\n  Lib.Components.Resistr r;\nend M;\n"
    [diag] = errors_of(lambda: flatten(parse(text, "M.mo"), libs=[str(library)]))
    assert diag.code == "EN001" and diag.span is not None and diag.span.line == 2
    assert "Lib.Components.Resistor" in str(diag.notes)


def test_a_syntax_error_in_a_used_library_file_is_located_in_that_file(library):
    text = "model M\n  Lib.Components.Broken b;\nend M;\n"
    diags = errors_of(lambda: flatten(parse(text, "M.mo"), libs=[str(library)]))
    assert diags[0].code.startswith("EP") and diags[0].span.file.endswith("Broken.mo")


@pytest.mark.parametrize("text, code, line", [
    ("within Lib.Examples;\nmodel Gain\nend Gain;\n", "EN005", 1),
    ("model Gain\nend Gain;\n", "EN005", 1),
    ("within Lib;\nmodel Amplifier\nend Amplifier;\n", "EN004", 2),
    ("within Lib;\nmodel Gain\nend Gain;\nmodel Other\nend Other;\n", "EN004", 4),
])
def test_a_misplaced_library_file_is_a_located_error(tmp_path, text, code, line):
    write_library(tmp_path, {"Lib/package.mo": "package Lib\nend Lib;\n", "Lib/Gain.mo": text})
    user = "model M\n  Lib.Gain g;\nend M;\n"
    [diag] = errors_of(lambda: flatten(parse(user, "M.mo"), libs=[str(tmp_path)]))
    assert (diag.code, diag.span.line) == (code, line) and diag.span.file.endswith("Gain.mo")


def test_an_unknown_within_package_is_located(tmp_path):
    (tmp_path / "M.mo").write_text("within Nowhere.Sub;\nmodel M\nend M;\n")
    [diag] = errors_of(lambda: flatten(parse_file(tmp_path / "M.mo")))
    assert diag.code == "EN001" and diag.span.line == 1


def test_the_cache_notices_a_changed_library_file(tmp_path, monkeypatch):
    """A second run uses the generated code only while every library file read is unchanged."""
    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path / "cache"))
    root = write_library(tmp_path / "lib")
    first = mphlang.load(None, "Lib.Examples.RC", libs=[str(root)])
    assert first.system.param_names and "r.R" in first.system.param_names
    resistor = root / "Lib" / "Components" / "Resistor.mo"
    resistor.write_text(resistor.read_text().replace("parameter Real R = 1;", "parameter Real R = 1, R2 = 3;"))
    second = mphlang.load(None, "Lib.Examples.RC", libs=[str(root)])
    assert "r.R2" in second.system.param_names and "codegen" in second.timings
