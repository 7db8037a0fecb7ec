"""Static checks of the .mph standard library and the example models (parser only, no pipeline).

The library must offer every component of SPEC §2 under its MSL name with the connectors and
parameters named there, document every class and parameter (description strings, SI units),
and use only the constructs of SPEC §1; every example model needs its experiment annotation
and a leading comment that says what it shows. The last test (skipped until the pipeline
lands) checks that `mph flatten` shows the description strings and units.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from library_support import MODELS, ROOT, SKIP_REASON, TEST_MODELS, pipeline_available
from mphlang.lang import ast
from mphlang.lang.parser import parse_file
from mphlang.library import folder_entries

LIBRARY = ROOT / "library"
PACKAGES = ("Modelica", "Electrical", "Translational", "Rotational", "Electromechanical", "Hydraulic",
            "Blocks", "Planar")

# SPEC §2: component -> names it must have (parameters, connectors, variables), own or inherited.
SPEC_COMPONENTS = {
    "Electrical": {
        "Pin": "v i", "OnePort": "p n v i", "Resistor": "R p n", "Conductor": "G p n", "Capacitor": "C p n",
        "Inductor": "L p n", "Ground": "p", "ConstantVoltage": "V p n", "StepVoltage": "V offset startTime",
        "SineVoltage": "V f phase offset", "SignalVoltage": "v p n", "ConstantCurrent": "I p n",
        "SignalCurrent": "i p n", "Diode": "Ids Vt Maxexp R p n", "IdealSwitch": "Ron Goff control p n",
        "VoltageSensor": "v p n", "CurrentSensor": "i p n",
    },
    "Translational": {
        "Flange": "s f", "Mass": "m flange_a flange_b s v a", "Spring": "c s_rel0 flange_a flange_b",
        "Damper": "d flange_a flange_b", "SpringDamper": "c d s_rel0", "Fixed": "s0 flange", "Force": "f flange",
        "ConstantForce": "f_constant flange", "ElastoGap": "c d s_rel0", "PositionSensor": "s flange",
        "SpeedSensor": "v flange", "AccSensor": "a flange", "RelSpeedSensor": "v_rel flange_a flange_b",
    },
    "Rotational": {
        "Flange": "phi tau", "Inertia": "J flange_a flange_b phi w a", "Spring": "c phi_rel0",
        "Damper": "d flange_a flange_b", "SpringDamper": "c d", "Fixed": "phi0 flange", "Torque": "tau flange",
        "ConstantTorque": "tau_constant flange", "IdealGear": "ratio flange_a flange_b", "AngleSensor": "phi flange",
        "SpeedSensor": "w flange",
    },
    "Electromechanical": {
        "EMF": "k p n flange", "TranslationalEMF": "k p n flange", "ElectrostaticTransducer": "epsA x0 p n flange",
    },
    "Hydraulic": {
        "Port": "p q", "PressureSource": "p port", "ConstantFlow": "q port", "SignalFlow": "q port",
        "Orifice": "Cd A rho dp_lin port_a port_b", "VariableOrifice": "Cd rho dp_lin A port_a port_b",
        "LaminarResistance": "R port_a port_b", "Inertance": "I port_a port_b", "Volume": "V beta p_start port",
        "CheckValve": "Cd A rho p_crack port_a port_b", "Accumulator": "V_gas0 p_precharge kappa port",
        "Cylinder": "A V0 beta port flange_a flange_b", "PressureSensor": "port p", "FlowSensor": "port_a port_b q",
    },
    "Blocks": {
        "Constant": "k y", "Step": "height offset startTime y", "Ramp": "height duration offset startTime y",
        "Sine": "amplitude f phase offset startTime y", "TimeTable": "table y", "Gain": "k u y",
        "Add": "k1 k2 u1 u2 y", "Feedback": "u1 u2 y", "Product": "u1 u2 y", "Division": "u1 u2 y", "Abs": "u y",
        "Integrator": "k y_start u y", "Derivative": "k T u y", "FirstOrder": "k T y_start u y",
        "SecondOrder": "k w D u y", "PI": "k T u y", "PID": "k Ti Td Nd u y", "TransferFunction": "b a u y",
        "StateSpace": "A B C D u y", "Limiter": "uMax uMin u y", "Table1D": "table u y",
        "Table2D": "table smoothness u1 u2 y", "MatrixGain": "K u y",
    },
    "Planar": {
        "Frame": "x y phi fx fy tau", "Fixed": "r phi frame", "Body": "m I g frame_a",
        "FixedTranslation": "r frame_a frame_b", "Revolute": "frame_a frame_b phi w",
        "Prismatic": "e frame_a frame_b s v", "SpringDamper": "c d s_rel0 frame_a frame_b",
    },
}
SHORT_CLASSES = {"Blocks": ("RealInput", "RealOutput", "BooleanInput", "BooleanOutput")}
SI_TYPES = ("Voltage Current Resistance Conductance Capacitance Inductance Length Position Distance Velocity "
            "Acceleration Force Mass Angle AngularVelocity AngularAcceleration Torque Inertia Pressure "
            "VolumeFlowRate Volume Area Density BulkModulus Time Frequency Power Energy "
            "TranslationalSpringConstant TranslationalDampingConstant RotationalSpringConstant "
            "RotationalDampingConstant ElectricCharge MagneticFlux Temperature").split()
# Plain-Real parameters that are dimensionless or whose unit depends on the use (signals, matrices).
UNITLESS_PARAMETERS = {"k", "k1", "k2", "Cd", "kappa", "Maxexp", "ratio", "Nd", "D", "b", "a", "A", "B", "C",
                       "table", "height", "offset", "amplitude", "y_start", "yd_start", "x_start", "xi_start",
                       "xd_start", "uMax", "uMin", "K", "grid"}


def _module(path: Path) -> ast.Module:
    return parse_file(path)


def _classes(package: ast.ClassDef) -> dict[str, ast.ClassDef]:
    return {e.name: e for e in package.body.elements if isinstance(e, ast.ClassDef)}


def _element_names(cls: ast.ClassDef, siblings: dict[str, ast.ClassDef]) -> set[str]:
    """Names of the components of `cls`, including those of its bases in the same package."""
    if isinstance(cls.body, ast.ShortClassBody):
        return set()
    names = {e.name for e in cls.body.elements if isinstance(e, ast.Component)}
    for element in cls.body.elements:
        if isinstance(element, ast.Extends) and element.base.parts[-1].name in siblings:
            names |= _element_names(siblings[element.base.parts[-1].name], siblings)
    return names


def _library(name: str, folder: Path = LIBRARY) -> ast.ClassDef:
    """The package stored in `folder/name/` as one ClassDef: package.mph's elements, then its files'."""
    path = folder / name
    if not path.is_dir():
        (cls,) = _module(folder / f"{name}.mph").classes
        return cls
    (package,) = _module(path / "package.mph").classes
    stored = tuple(_library(entry, path) for entry in folder_entries(path))
    return replace(package, body=replace(package.body, elements=package.body.elements + stored))


def _all_mph_files() -> list[Path]:
    return sorted([*LIBRARY.rglob("*.mph"), *MODELS.rglob("*.mph"), *TEST_MODELS.glob("*.mph")])


@pytest.mark.parametrize("path", _all_mph_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_file_parses(path):
    assert _module(path).classes


@pytest.mark.parametrize("name", PACKAGES)
def test_each_package_lives_in_its_own_folder(name):
    package = _library(name)
    assert package.name == name and package.restriction == "package" and package.description
    assert (LIBRARY / name / "package.mph").is_file() and (LIBRARY / name / "package.order").is_file()


def test_every_library_file_holds_one_class_within_its_folders_package():
    """MLS §13.4: `P/X.mph` defines class X `within P;`, `P/X/package.mph` defines package X."""
    for path in sorted(LIBRARY.rglob("*.mph")):
        module = _module(path)
        folder = path.parent.relative_to(LIBRARY).parts
        name = path.parent.name if path.stem == "package" else path.stem
        within = folder[:-1] if path.stem == "package" else folder
        assert [c.name for c in module.classes] == [name], path
        assert (module.within.dotted if module.within else "") == ".".join(within), path


def test_package_order_lists_every_class_of_its_folder_once():
    for order in sorted(LIBRARY.rglob("package.order")):
        listed = order.read_text().split()
        assert sorted(listed) == sorted(set(listed)) == sorted(folder_entries(order.parent)), order


@pytest.mark.parametrize("package_name", sorted(SPEC_COMPONENTS))
def test_spec_components_have_their_names(package_name):
    classes = _classes(_library(package_name))
    for component, required in SPEC_COMPONENTS[package_name].items():
        assert component in classes, f"{package_name}.{component} is missing"
        missing = set(required.split()) - _element_names(classes[component], classes)
        assert not missing, f"{package_name}.{component} lacks {sorted(missing)}"
    for short in SHORT_CLASSES.get(package_name, ()):
        assert isinstance(classes[short].body, ast.ShortClassBody)


def test_modelica_constants_and_si_types():
    modelica = _classes(_library("Modelica"))
    constants = {e.name for e in modelica["Constants"].body.elements if isinstance(e, ast.Component)}
    assert {"pi", "e", "g_n", "eps", "small", "inf"} <= constants
    si = _classes(_classes(modelica["Units"])["SI"])
    assert not set(SI_TYPES) - set(si), sorted(set(SI_TYPES) - set(si))
    for name, cls in si.items():
        units = [a for a in cls.body.modification.arguments if a.name == ("unit",)]
        assert len(units) == 1 and cls.description, name


def _documentation_problems(package: ast.ClassDef) -> list[str]:
    problems = []
    for cls in _classes(package).values():
        if not cls.description:
            problems.append(f"{cls.name}: no description string")
        if isinstance(cls.body, ast.ShortClassBody):
            continue
        for element in cls.body.elements:
            if isinstance(element, ast.Component) and element.prefix.variability == "parameter":
                if not element.description:
                    problems.append(f"{cls.name}.{element.name}: no description string")
                if element.type_name.dotted in ("Real", "Integer") and element.name not in UNITLESS_PARAMETERS:
                    unit = element.modification and any(a.name == ("unit",) for a in element.modification.arguments)
                    if element.type_name.dotted == "Real" and not unit:
                        problems.append(f"{cls.name}.{element.name}: Real parameter without a unit")
            if isinstance(element, ast.Component) and element.annotation is not None:
                problems.append(f"{cls.name}.{element.name}: annotation")
    return problems


@pytest.mark.parametrize("name", [p for p in PACKAGES if p != "Modelica"])
def test_classes_and_parameters_are_documented_with_units(name):
    assert not _documentation_problems(_library(name))


def test_example_models_have_experiment_and_comment():
    for path in sorted(MODELS.rglob("*.mph")):
        assert path.read_text().startswith("//"), f"{path.name}: no leading comment saying what it shows"
        (model,) = _module(path).classes
        if model.restriction == "package":
            continue  # the parts of the models beside it (models/vehicle/Car.mph)
        annotation = model.body.annotation
        assert annotation is not None, path.name
        (experiment,) = [a for a in annotation.arguments if a.name == ("experiment",)]
        keys = {a.name[0] for a in experiment.modification.arguments}
        assert {"StartTime", "StopTime", "Tolerance", "Interval"} <= keys, path.name


@pytest.mark.skipif(not pipeline_available(), reason=SKIP_REASON)
@pytest.mark.parametrize(("component", "texts"), [
    ("Electrical.Resistor", ("Resistance", "Ohm")),
    ("Translational.Mass", ("Mass of the sliding mass", "kg")),
    ("Rotational.Inertia", ("Moment of inertia", "kg.m2")),
    ("Hydraulic.Orifice", ("Discharge coefficient", "Orifice area", "m2")),
    ("Planar.Body", ("Mass of the body", "kg")),
    ("Electromechanical.EMF", ("Transformation coefficient", "N.m/A")),
])
def test_flatten_shows_descriptions_and_units(mph, component, texts):
    completed = mph("flatten", "-m", component)  # a full name: no file needed
    assert completed.returncode == 0, completed.stderr
    for text in texts:
        assert text in completed.stdout
