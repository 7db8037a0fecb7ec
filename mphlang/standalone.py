"""`mph compile -o DIR`: the generated model as a folder that runs with numpy and scipy alone.

DIR gets the generated module (`model.py`), the solve IR it was printed
from (`model.ir.json`, for other back ends and tools), a copy of our own
runtime package (`mphlang_runtime/`, numpy and scipy only — the
architecture test keeps it so) and `run.py`, which simulates with the
experiment's settings and writes `result.csv`.
"""

from __future__ import annotations

import shutil
from pathlib import Path

RUN_SCRIPT = '''\
"""Simulate the compiled model with the experiment's settings: python run.py [STOP]."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import model  # noqa: E402
from mphlang_runtime.simulate import simulate  # noqa: E402

system = model.make_system()
experiment = system.experiment
stop = float(sys.argv[1]) if len(sys.argv) > 1 else experiment.get("StopTime", 1.0)
result = simulate(system, experiment.get("StartTime", 0.0), stop, rtol=experiment.get("Tolerance", 1e-6),
                  simplified=system.simplified)
result.to_csv(Path(__file__).resolve().parent / "result.csv")
print(result.status, result.t_reached, "->", "result.csv")
'''


def write_standalone(model, folder: Path) -> Path:
    """Write the standalone folder for `model` (a `session.Model`) and return it."""
    from . import runtime

    from .compiler import solveir

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "model.py").write_text(model.compiled.source)
    ir = model.compiled.ir or solveir.build(model.structured)  # a cache hit has the code only
    (folder / "model.ir.json").write_text(ir.to_json())
    target = folder / "mphlang_runtime"
    if target.exists():
        shutil.rmtree(target)
    source = Path(runtime.__file__).resolve().parent
    shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    (folder / "run.py").write_text(RUN_SCRIPT)
    return folder
