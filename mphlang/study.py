"""Study files: one model, its settings, criteria, an optimization and a sweep (TOML or JSON).

The format is in the README ("Study files"). Every key is checked: an unknown one is an
error naming the keys that are allowed, so a typo never silently changes a study. Paths in
the file are relative to the file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from .session import ModelUsageError

TOP_KEYS = {"model", "class", "libs", "simulate", "parameters", "inputs", "criteria", "optimize", "sweep"}
SIMULATE_KEYS = {"start", "stop", "interval", "points", "solver", "rtol", "atol"}
OPTIMIZE_KEYS = {"objective", "method", "seed", "parameters", "constraints", "options"}
OPTION_KEYS = {"maxiter", "popsize", "polish", "tol", "history", "plot", "workers", "x0"}
CONSTRAINT_KEYS = {"criterion", "min", "max", "weight"}
SWEEP_KEYS = {"design", "samples", "seed", "output", "parameters", "workers"}


@dataclass
class Study:
    """A parsed study file; paths resolved against its folder."""

    path: Path
    model: Path
    model_class: str | None = None
    libs: list[str] = field(default_factory=list)
    simulate: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)
    criteria: dict = field(default_factory=dict)
    optimize: dict = field(default_factory=dict)
    sweep: dict = field(default_factory=dict)

    def load_model(self):
        from .session import load

        return load(self.model, self.model_class, self.libs)

    def simulate_args(self) -> dict:
        """Keyword arguments of `Model.simulate` (and of sweep / optimize): settings, fixed parameters, inputs."""
        return {**self.simulate, "params": dict(self.parameters), "inputs": dict(self.inputs)}

    def file(self, name: str | None) -> Path | None:
        """A path of the study, relative to its folder."""
        return None if name is None else (self.path.parent / name)


def load_study(path: str | Path) -> Study:
    """Read and check a study file (`.toml` or `.json`); ModelUsageError for any mistake."""
    path = Path(path)
    data = _read(path)
    _keys(data, TOP_KEYS, path.name)
    if "model" not in data:
        raise ModelUsageError(f"{path}: a study needs `model = \"path/to/Model.mph\"`")
    folder = path.parent
    model = folder / str(data["model"])
    if not model.is_file():
        raise ModelUsageError(f"{path}: model file {data['model']} not found (looked at {model})")
    simulate = _table(data, "simulate", path)
    _keys(simulate, SIMULATE_KEYS, f"{path.name} [simulate]")
    optimize = _table(data, "optimize", path)
    _keys(optimize, OPTIMIZE_KEYS, f"{path.name} [optimize]")
    _keys(optimize.get("options", {}), OPTION_KEYS, f"{path.name} [optimize.options]")
    for k, constraint in enumerate(optimize.get("constraints", [])):
        _keys(constraint, CONSTRAINT_KEYS, f"{path.name} [[optimize.constraints]] #{k + 1}")
    sweep = _table(data, "sweep", path)
    _keys(sweep, SWEEP_KEYS, f"{path.name} [sweep]")
    return Study(path=path, model=model, model_class=data.get("class"),
                 libs=[str(folder / lib) for lib in data.get("libs", [])], simulate=simulate,
                 parameters=_numbers(_table(data, "parameters", path), f"{path.name} [parameters]"),
                 inputs=_inputs(_table(data, "inputs", path), folder, path.name),
                 criteria={str(k): str(v) for k, v in _table(data, "criteria", path).items()},
                 optimize=optimize, sweep=sweep)


def _read(path: Path) -> dict:
    if not path.is_file():
        raise ModelUsageError(f"no such study file: {path}")
    text = path.read_text()
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            import tomllib

            data = tomllib.loads(text)
    except (ValueError, json.JSONDecodeError) as exc:  # tomllib.TOMLDecodeError is a ValueError
        raise ModelUsageError(f"{path}: not a valid {'JSON' if path.suffix.lower() == '.json' else 'TOML'} "
                              f"file: {exc}") from None
    if not isinstance(data, dict):
        raise ModelUsageError(f"{path}: a study is a table of keys")
    return data


def _keys(table, allowed: set, where: str) -> None:
    if not isinstance(table, dict):
        raise ModelUsageError(f"{where}: expected a table of keys, got {table!r}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        import difflib

        close = difflib.get_close_matches(unknown[0], sorted(allowed), n=1)
        hint = f"; did you mean `{close[0]}`?" if close else ""
        raise ModelUsageError(f"{where}: unknown key `{unknown[0]}`{hint} (allowed: {', '.join(sorted(allowed))})")


def _table(data: dict, key: str, path: Path) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ModelUsageError(f"{path.name}: `{key}` must be a table, got {value!r}")
    return dict(value)


def _numbers(table: dict, where: str) -> dict:
    out = {}
    for name, value in table.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ModelUsageError(f"{where}: `{name}` must be a number, got {value!r}")
        out[name] = float(value)
    return out


def _inputs(table: dict, folder: Path, where: str) -> dict:
    """Inputs: a number, or a CSV file of (time, value) rows relative to the study."""
    from .cli import UsageError, _input_table

    inputs = {}
    for name, value in table.items():
        if isinstance(value, str):
            try:
                inputs[name] = _input_table(name, str(folder / value))
            except (UsageError, OSError) as exc:
                raise ModelUsageError(f"{where} [inputs]: {exc}") from None
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            inputs[name] = float(value)
        else:
            raise ModelUsageError(f"{where} [inputs]: `{name}` must be a number or a CSV file name, got {value!r}")
    return inputs


def sweep_values(name: str, spec):
    """A sweep parameter's values from a study or `-p`: "LO:HI:STEP" (a range, HI included),
    "LO:HI" (bounds, for a Latin hypercube), "A,B,C" or a list (values), or one number."""
    if isinstance(spec, (list, tuple)):
        return [_number(name, v) for v in spec]
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return [float(spec)]
    text = str(spec).strip()
    if ":" in text:
        parts = [_number(name, p) for p in text.split(":")]
        if len(parts) == 2:
            lo, hi = parts
            if lo > hi:
                raise ModelUsageError(f"`{name}={text}`: the lower bound {lo:g} is above the upper bound {hi:g}")
            return (lo, hi)
        if len(parts) != 3:
            raise ModelUsageError(f"`{name}={text}`: a range is LO:HI:STEP (or LO:HI for bounds)")
        return _range(name, text, *parts)
    return [_number(name, p) for p in text.split(",")]


def _range(name: str, text: str, lo: float, hi: float, step: float) -> list[float]:
    if lo > hi:
        raise ModelUsageError(f"`{name}={text}`: the lower bound {lo:g} is above the upper bound {hi:g}")
    if step <= 0:
        raise ModelUsageError(f"`{name}={text}`: the step must be positive")
    count = int((hi - lo) / step + 1e-9) + 1
    if count > 1_000_000:
        raise ModelUsageError(f"`{name}={text}`: {count} values; that is too many runs")
    return [lo + k * step for k in range(count)]


def _number(name: str, text) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise ModelUsageError(f"`{name}`: `{text}` is not a number") from None
