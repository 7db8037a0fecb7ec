"""A model written by `mph compile` switches its state set with numpy and scipy alone.

The Cartesian pendulum's state set must change its choice of states as the mass swings (x stops
determining y where the rod is horizontal-going-vertical, and the other way round). The
standalone folder is run in a subprocess in which `mphlang`, symengine and lark cannot be
imported, so nothing of the compiler can take part; the rod constraint x^2 + y^2 = L^2 and the
energy 1/2 m v^2 + m g y must hold along the whole run.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

import mphlang
from mphlang.standalone import write_standalone

MODELS = Path(__file__).resolve().parents[2] / "models" / "mechanical"
MODEL = MODELS / "CartesianPendulum.mph"

DRIVER = '''\
import json, sys
for blocked in ("mphlang", "symengine", "sympy", "lark"):
    sys.modules[blocked] = None  # any import of them raises ImportError
sys.path.insert(0, sys.argv[1])
import model
from mphlang_runtime.simulate import simulate
system = model.make_system()
result = simulate(system, 0.0, float(sys.argv[2]), rtol=1e-6, atol=1e-8, points=201)
names = sys.argv[3].split(",")
print(json.dumps({"status": result.status, "message": result.message, "stats": result.stats,
                  "values": {n: list(map(float, result[n])) for n in names if n in result.names},
                  "names": list(result.names)}))
'''


def test_standalone_pendulum_switches_states_without_the_compiler(tmp_path):
    folder = write_standalone(mphlang.load(MODEL), tmp_path / "build")
    report = _run_standalone(folder, tmp_path, 3.0, ("x", "y", "vx", "vy"))
    assert report["stats"]["state_switches"] >= 1
    values = {name: np.array(v) for name, v in report["values"].items()}
    assert len(values) == 4, report["names"][:40]
    x, y, vx, vy = (values[n] for n in ("x", "y", "vx", "vy"))
    assert np.max(np.abs(np.hypot(x, y) - 1.0)) < 1e-6  # L = 1
    energy = 0.5 * (vx**2 + vy**2) + 9.81 * y  # per unit mass, m = 1
    assert np.max(np.abs(energy - energy[0])) < 1e-3 * 9.81
    assert np.ptp(x) > 1.6  # swung from +60 deg to -60 deg: x from +0.87 to -0.87
    reference = mphlang.load(MODEL).simulate(stop=3.0, rtol=1e-6, atol=1e-8, points=201)
    for name, trajectory in values.items():
        # the same generated code and runtime in this process: the same trajectory
        np.testing.assert_allclose(trajectory, reference[name], atol=1e-9)


def test_standalone_four_bar_gives_up_the_rocker_angle_at_its_extremes(tmp_path):
    model = MODELS / "FourBarRockerStates.mph"
    folder = write_standalone(mphlang.load(model), tmp_path / "build")
    names = ("jointA.phi", "rocker.body.phi", "coupler.frame_b.x", "coupler.frame_b.y")
    report = _run_standalone(folder, tmp_path, 1.2, names)
    assert report["stats"]["state_switches"] >= 1  # the rocker angle is given up at its first extreme
    values = {name: np.array(v) for name, v in report["values"].items()}
    assert len(values) == 4, report["names"][:40]
    # C = coupler.frame_b stays on the circle of radius c = 0.45 about D = (0.55, 0)
    closure = np.hypot(values["coupler.frame_b.x"] - 0.55, values["coupler.frame_b.y"]) - 0.45
    assert np.max(np.abs(closure)) < 1e-6
    assert np.ptp(values["jointA.phi"]) > 2 * np.pi  # the crank has made a full turn
    reference = mphlang.load(model).simulate(stop=1.2, rtol=1e-6, atol=1e-8, points=201)
    for name, trajectory in values.items():
        np.testing.assert_allclose(trajectory, reference[name], atol=1e-9)


def _run_standalone(folder: Path, tmp_path: Path, stop: float, names) -> dict:
    """Simulate the standalone `folder` to `stop` in a subprocess without the compiler; its report."""
    (tmp_path / "driver.py").write_text(DRIVER)
    done = subprocess.run([sys.executable, str(tmp_path / "driver.py"), str(folder), str(stop), ",".join(names)],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["status"] == "success", report["message"]
    return report
