"""Sweeps: one compile, designs, failed runs recorded, serial = process pool = Dask, bad input refused."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from mphlang import ModelUsageError
from mphlang.analyses import design_runs, to_xarray

CRITERIA = {"ise": "integral(mass.s^2)", "peak": "max(abs(mass.v))"}
RUN = {"stop": 2.0, "points": 201, "rtol": 1e-6}
COMPARED = ["springDamper.d", "springDamper.c", "ise", "peak", "status", "message"]


@pytest.fixture(scope="module")
def serial(oscillator):
    values = {"springDamper.d": [1.0, 4.0, 10.0], "springDamper.c": [50.0, 100.0]}
    return oscillator.sweep(values, CRITERIA, workers=1, progress=False, **RUN)


def test_grid_gives_every_combination_with_the_analytic_ise(serial):
    assert len(serial) == 6 and (serial["status"] == "success").all()
    assert list(serial.columns[:4]) == ["springDamper.d", "springDamper.c", "ise", "peak"]
    # ise over a long run -> x0^2 (1 + 4 zeta^2) / (4 zeta w); at d = 10, c = 100 the 2 s tail is e^-20
    row = serial[(serial["springDamper.d"] == 10.0) & (serial["springDamper.c"] == 100.0)].iloc[0]
    assert row["ise"] == pytest.approx(0.01 * 2 / 20, rel=1e-4)


def test_process_pool_gives_the_serial_table(oscillator, serial):
    parallel = oscillator.sweep({"springDamper.d": [1.0, 4.0, 10.0], "springDamper.c": [50.0, 100.0]}, CRITERIA,
                                workers=2, progress=False, **RUN)
    pd.testing.assert_frame_equal(parallel[COMPARED], serial[COMPARED])


@pytest.mark.slow  # a LocalCluster of two processes starts in ~5 s idle, 20 s on a loaded machine
def test_dask_local_cluster_gives_the_serial_table(oscillator, serial):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        table = oscillator.sweep({"springDamper.d": [1.0, 4.0, 10.0], "springDamper.c": [50.0, 100.0]}, CRITERIA,
                                 scheduler=client, progress=False, **RUN)
        # the compiled model travelled once per worker: each worker built its system once
        built = client.run(lambda: sorted(__import__("mphlang.runtime.analysis.runs", fromlist=["_SYSTEMS"])._SYSTEMS))
    pd.testing.assert_frame_equal(table[COMPARED], serial[COMPARED])
    assert all(len(keys) == 1 for keys in built.values())


def test_failed_runs_are_recorded_and_the_study_goes_on(oscillator):
    table = oscillator.sweep({"mass.m": [1.0, 0.0, 2.0]}, CRITERIA, workers=1, progress=False, **RUN)
    assert list(table["status"]) == ["success", "failed", "success"]
    assert table["message"][1] and np.isnan(table["ise"][1]) and np.isfinite(table["ise"][2])


def test_python_callables_and_lhs(oscillator):
    table = oscillator.sweep({"springDamper.d": (1.0, 20.0)}, {"end": lambda r: r.final("mass.s")}, design="lhs",
                             samples=4, seed=3, workers=1, progress=False, **RUN)
    assert len(table) == 4 and table["springDamper.d"].between(1, 20).all()
    again = design_runs({"springDamper.d": (1.0, 20.0)}, "lhs", 4, 3)
    assert [r["springDamper.d"] for r in again] == list(table["springDamper.d"])
    assert np.isfinite(table["end"]).all()


def test_zip_design_and_xarray(oscillator, serial):
    runs = design_runs({"a": [1, 2, 3], "b": [4, 5, 6]}, "zip")
    assert runs == [{"a": 1.0, "b": 4.0}, {"a": 2.0, "b": 5.0}, {"a": 3.0, "b": 6.0}]
    pytest.importorskip("xarray")
    data = to_xarray(serial)
    assert data["ise"].shape == (3, 2)


@pytest.mark.parametrize("values, criteria, message", [
    ({"springDamper.dd": [1.0]}, CRITERIA, "no parameter `springDamper.dd`"),
    ({"springDamper.d": (5.0, 1.0)}, CRITERIA, "lower bound 5 is above the upper bound 1"),
    ({"springDamper.d": [1.0]}, {"bad": "max(mass.ss)"}, "no variable `mass.ss`"),
])
def test_bad_requests_are_refused_before_any_run(oscillator, values, criteria, message):
    design = "lhs" if isinstance(next(iter(values.values())), tuple) else "grid"
    with pytest.raises(ModelUsageError, match=message):
        oscillator.sweep(values, criteria, design=design, samples=3, workers=1, progress=False, **RUN)


def test_structural_parameters_are_refused():
    from pathlib import Path

    import mphlang

    chain = mphlang.load(Path(__file__).resolve().parents[2] / "models" / "mechanical" / "MassChain.mph")
    with pytest.raises(ModelUsageError, match="`N` is a structural parameter .*the size of `link`"):
        chain.sweep({"N": [2, 3]}, {"end": "final(mass[1].s)"}, workers=1, progress=False)


def test_a_sweep_compiles_once(tmp_path, monkeypatch):
    """On an empty code cache the code generator runs once for a serial and a parallel sweep."""
    from pathlib import Path

    import mphlang
    from mphlang.compiler import codegen

    monkeypatch.setenv("MPH_CACHE_DIR", str(tmp_path))
    calls = []
    real = codegen.generate
    monkeypatch.setattr(codegen, "generate", lambda *a, **k: calls.append(1) or real(*a, **k))
    model = mphlang.load(Path(__file__).resolve().parents[2] / "models" / "mechanical" / "DampedOscillator.mph")
    values = {"springDamper.d": [2.0, 5.0, 8.0, 11.0]}
    serial = model.sweep(values, CRITERIA, workers=1, progress=False, **RUN)
    parallel = model.sweep(values, CRITERIA, workers=2, progress=False, **RUN)
    assert len(calls) == 1
    pd.testing.assert_frame_equal(parallel[["ise", "peak"]], serial[["ise", "peak"]])
