"""A model found in the cache runs without importing the compiler, symengine, sympy or lark.

Start-up time of a cached model is what a user waits for on every run; importing the symbolic
stack cost half a second of it. The cache is filled in this process, the cached run happens in
a fresh interpreter, which reports the modules it loaded.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mphlang

MODEL = Path(__file__).resolve().parents[2] / "models" / "electrical" / "RLC.mph"

PROBE = """
import json, sys, mphlang
result = mphlang.load(sys.argv[1]).simulate(stop=1e-3)
heavy = ("symengine", "sympy", "lark", "mphlang.compiler.codegen", "mphlang.compiler.flatten",
         "mphlang.compiler.structure", "mphlang.lang.parser")
print(json.dumps({"status": result.status,
                  "loaded": sorted(m for m in sys.modules if m.startswith(heavy))}))
"""


def test_a_cache_hit_loads_no_compiler(tmp_path, monkeypatch):
    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path / "cache"))
    assert mphlang.load(MODEL).simulate(stop=1e-3).status == "success"  # fills the cache
    done = subprocess.run([sys.executable, "-c", PROBE, str(MODEL)], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "MPH_CACHE_DIR": str(tmp_path / "cache")})
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["status"] == "success"
    assert report["loaded"] == []


COMPILE_PROBE = """
import json, sys, mphlang
result = mphlang.load(sys.argv[1]).simulate(stop=1e-3)
print(json.dumps({"status": result.status, "sympy": "sympy" in sys.modules}))
"""


def test_a_compile_does_not_import_sympy(tmp_path):
    """The compiler works on symengine alone: sympy costs 0.5 s to import, and a comparison of a
    symengine value with a Python object (`None in [x, y]`) pulls it in through symengine's
    sympify; an empty cache must not pay for that."""
    done = subprocess.run([sys.executable, "-c", COMPILE_PROBE, str(MODEL)], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "MPH_CACHE_DIR": str(tmp_path / "empty")})
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report == {"status": "success", "sympy": False}
