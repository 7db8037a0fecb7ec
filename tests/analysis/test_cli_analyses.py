"""mph sweep and mph optimize: one subprocess smoke test each; mph linearize --bode and bad input in-process."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from mphlang.cli import main

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

OSCILLATOR = str(ROOT / "models" / "mechanical" / "DampedOscillator.mph")
FAST = ["--stop", "2", "--points", "201", "--rtol", "1e-6"]


def _mph(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mphlang.cli", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


@pytest.mark.slow  # a process pool of two on a loaded machine
def test_mph_sweep_writes_the_table(tmp_path):
    out = tmp_path / "table.csv"
    proc = _mph("sweep", OSCILLATOR, "-p", "springDamper.d=2:10:4", "--criteria", "ise=integral(mass.s^2)",
                "--criteria", "max(mass.v)", "--workers", "2", "-o", str(out), *FAST)
    assert proc.returncode == 0, proc.stderr
    assert "sweep: 3 runs (0 failed)" in proc.stdout
    table = pd.read_csv(out)
    assert list(table["springDamper.d"]) == [2.0, 6.0, 10.0]
    assert list(table.columns[:3]) == ["springDamper.d", "ise", "max(mass.v)"]
    assert table["ise"].is_monotonic_decreasing


@pytest.mark.slow  # about ten sensitivity runs in a subprocess
def test_mph_optimize_reads_a_study(tmp_path):
    study = tmp_path / "study.toml"
    study.write_text(f'''
model = "{OSCILLATOR}"
[simulate]
stop = 2.5
points = 251
rtol = 1e-8
[criteria]
ise = "integral(mass.s^2)"
[optimize]
objective = "ise"
method = "gradient"
[optimize.parameters]
"springDamper.d" = [0.5, 60.0]
[optimize.options]
x0 = [30.0]
history = "history.csv"
plot = "convergence.png"
''')
    proc = _mph("optimize", str(study))
    assert proc.returncode == 0, proc.stderr
    assert "optimum: springDamper.d = 10.00" in proc.stdout or "optimum: springDamper.d = 9.99" in proc.stdout
    assert (tmp_path / "history.csv").is_file() and (tmp_path / "convergence.png").stat().st_size > 1000


def test_mph_linearize_bode(mph, tmp_path):
    """In-process (`mph linearize` has its subprocess test in tests/e2e/test_cli.py)."""
    proc = mph("linearize", HERE / "models" / "RLCFilter.mph", "--bode", "bode.png")
    assert proc.returncode == 0, proc.stderr
    assert "bode plot written" in proc.stdout and (tmp_path / "bode.png").stat().st_size > 1000


@pytest.mark.parametrize("args, message", [
    (["sweep", OSCILLATOR, "-p", "springDamper.dd=1:3:1"], "no parameter `springDamper.dd`"),
    (["sweep", OSCILLATOR, "-p", "springDamper.d=5:1", "--design", "lhs", "--samples", "3"],
     "lower bound 5 is above the upper bound 1"),
    (["sweep", OSCILLATOR, "-p", "springDamper.d=1:3:1", "--criteria", "max(mass.ss)"], "no variable `mass.ss`"),
    (["sweep", str(ROOT / "models" / "mechanical" / "MassChain.mph"), "-p", "N=2,3"],
     "`N` is a structural parameter"),
    (["linearize", OSCILLATOR, "--bode", "x.png"], "needs inputs"),
])
def test_bad_input_is_one_line_with_status_2_and_nothing_run(args, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    status = main(args + (["-o", str(tmp_path / "t.csv")] if args[0] == "sweep" else []))
    err = capsys.readouterr().err.strip()
    assert status == 2
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "t.csv").exists()


def test_a_bad_study_key_is_named(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text(f'model = "{OSCILLATOR}"\n[optimize]\nobjectiv = "x"\n')
    assert main(["optimize", str(study)]) == 2
    assert "unknown key `objectiv`; did you mean `objective`?" in capsys.readouterr().err


def test_a_json_study_sweeps_in_process(tmp_path, capsys):
    import json

    study = tmp_path / "study.json"
    study.write_text(json.dumps({
        "model": OSCILLATOR, "simulate": {"stop": 1.0, "points": 101, "rtol": 1e-6},
        "criteria": {"end": "final(mass.s)"},
        "sweep": {"parameters": {"springDamper.d": [1.0, 3.0]}, "workers": 1, "output": "out.csv"}}))
    assert main(["sweep", str(study), "--no-progress"]) == 0
    table = pd.read_csv(tmp_path / "out.csv")
    assert list(table["springDamper.d"]) == [1.0, 3.0] and (table["status"] == "success").all()
    assert "sweep: 2 runs (0 failed)" in capsys.readouterr().out


def test_the_readme_study_example_is_a_valid_study(tmp_path):
    """The study format documented in the README loads: every key it shows is one load_study knows."""
    import re

    from mphlang.study import load_study, sweep_values

    text = (ROOT / "README.md").read_text()
    block = re.search(r"### Study files.*?```toml\n(.*?)```", text, re.S).group(1)
    study_file = tmp_path / "study.toml"
    study_file.write_text(block.replace('"../models/mechanical/DampedOscillator.mph"', repr(OSCILLATOR).replace("'", '"')))
    study = load_study(study_file)
    assert study.optimize["objective"] == "ise" and study.optimize["parameters"]["springDamper.d"] == [0.1, 100.0]
    assert sweep_values("springDamper.d", study.sweep["parameters"]["springDamper.d"])[:3] == [1.0, 2.0, 3.0]
