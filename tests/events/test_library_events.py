"""The library's switching components generate events (not noEvent) and simulate with both solvers."""

from pathlib import Path

import pytest
from event_support import ROOT, SOLVERS

LIBRARY_TESTS = ROOT / "tests" / "library" / "models"

# (test file, model, relation text that must be an indicator or a time event, library source line)
def _line_of(package: str, text: str) -> str:
    """`Class.mph:LINE:COL` of the first line containing `text` in the files of library/Package/."""
    folder = Path(__file__).resolve().parents[2] / "library" / package
    for path in sorted(folder.glob("*.mph")):
        for number, line in enumerate(path.read_text().splitlines(), start=1):
            if text in line:
                return f"{path.name}:{number}:{len(line) - len(line.lstrip()) + 1}"
    raise AssertionError(f"{text!r} not in {folder}")


SWITCHING = [
    ("ElectricalTests.mph", "ElectricalTests.SwitchedRC", "time event", None),
    ("ElectricalTests.mph", "ElectricalTests.DiodeSweep", "diode.Maxexp < diode.v/diode.Vt",
     _line_of("Electrical", "i = if v/Vt > Maxexp")),
    ("TranslationalTests.mph", "TranslationalTests.GapImpact", "gap.s_rel < gap.s_rel0",
     _line_of("Translational", "f = if s_rel < s_rel0")),
    ("HydraulicTests.mph", "HydraulicTests.CheckValveOneWay", "valve.p_crack < valve.dp", "CheckValve.mph:"),
    # the Limiter's input is substituted by the sine that drives it: only its source line is fixed
    ("BlocksTests.mph", "BlocksTests.MathBlocks", "", _line_of("Blocks", "y = if u > uMax then uMax")),
]


def _model(file, name):
    import mphlang

    key = (file, name)
    if key not in _CACHE:
        _CACHE[key] = mphlang.load(str(LIBRARY_TESTS / file), name)
    return _CACHE[key]


_CACHE: dict = {}


@pytest.mark.parametrize("file, name, relation, where", SWITCHING, ids=[s[1].split(".")[1] for s in SWITCHING])
def test_switching_component_has_an_event_indicator(file, name, relation, where):
    system = _model(file, name).system
    if relation == "time event":
        assert system.next_time_event is not None and system.next_time_event(0.0, system.p) < 1.0
        return
    descriptions = {(i.description, i.location.rsplit("/", 1)[-1]) for i in system.event_indicators}
    assert any(relation in d and loc.startswith(where) for d, loc in descriptions), descriptions


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("file, name, relation, where", SWITCHING, ids=[s[1].split(".")[1] for s in SWITCHING])
def test_switching_component_simulates_through_its_events(file, name, relation, where, solver):
    result = _model(file, name).simulate(solver=solver)
    assert result.status == "success", result.message
    assert result.stats["events"] >= 1
    if relation == "time event":
        assert any(d.startswith("time event") for _, d in result.events)
    else:
        assert any(relation in d and where in d for _, d in result.events), result.events
