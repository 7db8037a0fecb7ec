"""The bundled Modelica.Units (SI, NonSI, Conversions) as models written for other tools use them.

The physics check heats a body with a constant heat flow: m*cp*der(T) = Q, so
T(t) = T0 + Q*t/(m*cp); the model starts from `from_degC(20)` and reports `to_degC(T)`,
so the check also exercises the conversion functions (K = degC + 273.15).
"""

from __future__ import annotations

import pytest

import mphlang
from mphlang.compiler.flatten import flatten
from mphlang.lang.diagnostics import CompileError
from mphlang.lang.parser import parse

HEATING = """model Heating
  import SI = Modelica.Units.SI;
  import Modelica.Units.Conversions.{from_degC, to_degC};
  parameter SI.Mass m = 2;
  parameter SI.SpecificHeatCapacity cp = 500;
  parameter SI.HeatFlowRate Q = 1000;
  parameter SI.ThermalConductivity lambda = 15;
  parameter SI.MolarMass M = 0.018;
  parameter Modelica.Units.NonSI.AngularVelocity_rpm n = 60;
  SI.AngularVelocity w = Modelica.Units.Conversions.from_rpm(n);
  SI.Temperature T(start = from_degC(20), fixed = true);
  Modelica.Units.NonSI.Temperature_degC T_degC = to_degC(T);
equation
  m * cp * der(T) = Q;
  annotation(experiment(StopTime = 10));
end Heating;
"""

# (type of Modelica.Units.SI, its unit in the MSL): a sample across the MSL's chapters
MSL_UNITS = [
    ("SpecificHeatCapacity", "J/(kg.K)"), ("ThermalConductivity", "W/(m.K)"), ("HeatFlowRate", "W"),
    ("MolarMass", "kg/mol"), ("DynamicViscosity", "Pa.s"), ("Density", "kg/m3"),
    ("MagneticFluxDensity", "T"), ("Inductance", "H"), ("Illuminance", "lx"),
    ("CoefficientOfHeatTransfer", "W/(m2.K)"), ("SpecificEnthalpy", "J/kg"), ("Frequency", "Hz"),
    ("AngularAcceleration", "rad/s2"), ("MomentOfInertia", "kg.m2"), ("Permittivity", "F/m"),
]


@pytest.fixture(scope="module")
def heating():
    return flatten([parse(HEATING, "Heating.mph")])


@pytest.mark.parametrize(("name", "unit"), MSL_UNITS)
def test_si_types_carry_the_msl_unit(name, unit):
    text = f"model M\n  Modelica.Units.SI.{name} x = 1;\nend M;\n"
    assert flatten([parse(text, "M.mph")]).variables["x"].unit == unit


def test_every_si_type_of_the_msl_is_bundled():
    """The MSL 4.0 Modelica.Units.SI declares about 500 types (sub-packages not counted)."""
    from mphlang.library import LIBRARY_DIR

    text = (LIBRARY_DIR / "Modelica" / "Units" / "SI.mph").read_text()
    declared = [line for line in text.splitlines() if line.lstrip().startswith("type ")]
    assert len(declared) >= 450
    assert all("unit =" in line or "= Real" not in line for line in declared)


def test_declarations_keep_their_units(heating):
    units = {name: heating.variables[name].unit for name in ("cp", "lambda", "M", "n", "w", "T", "T_degC")}
    assert units == {"cp": "J/(kg.K)", "lambda": "W/(m.K)", "M": "kg/mol", "n": "rev/min", "w": "rad/s",
                     "T": "K", "T_degC": "degC"}


def test_heating_from_20_degc_matches_the_linear_rise(tmp_path, monkeypatch):
    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "Heating.mph"
    path.write_text(HEATING)
    result = mphlang.load(path).simulate(rtol=1e-8, points=11)
    for t, kelvin, celsius in zip(result.t, result["T"], result["T_degC"]):
        assert kelvin == pytest.approx(293.15 + 1000 * t / (2 * 500), abs=1e-6)
        assert celsius == pytest.approx(kelvin - 273.15, abs=1e-9)
    assert result["w"][-1] == pytest.approx(2 * 3.141592653589793, rel=1e-12)  # 60 rpm = 2*pi rad/s


def test_an_unknown_si_type_is_located_and_suggests_the_closest():
    text = "model M\n  Modelica.Units.SI.SpecificHeatCapacty cp = 1;\nend M;\n"
    with pytest.raises(CompileError) as info:
        flatten([parse(text, "M.mph")])
    first = info.value.diagnostics[0]
    assert first.code == "EN001" and first.span.line == 2
    assert "SpecificHeatCapacity" in str(info.value)
