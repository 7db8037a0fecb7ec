"""Many runs of one compiled model: serial, on a local process pool, or on a Dask cluster.

The compiled model travels as its generated source (`CompiledSource`): each worker process
executes it once, keyed by its hash, and every run after that only sets parameters, so a
study of thousands of runs compiles nothing. Runs are deterministic (one BLAS thread, the
same code), so the records of a parallel study equal those of the serial one.

A run that fails (initialization, the solver, an exception in a criterion) is recorded with
its status and message; it never stops the study.
"""

from __future__ import annotations

import hashlib
import linecache
import math
import os
import pickle
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np

from ..simulate import simulate
from ..system import DAESystem
from .criteria import CriterionError, evaluate_all
from .settings import RunSettings

TASKS_PER_WORKER = 8  # runs are sent in chunks: about this many chunks per worker balance the load
_SYSTEMS: dict[str, DAESystem] = {}  # per process: digest of the generated source -> its system


@dataclass(frozen=True)
class CompiledSource:
    """The generated module of a model, as workers receive it; `system()` executes it once per process."""

    source: str

    @property
    def digest(self) -> str:
        return hashlib.sha256(self.source.encode()).hexdigest()[:24]

    def system(self) -> DAESystem:
        """The DAESystem of the source, built on the first call in this process."""
        key = self.digest
        if key not in _SYSTEMS:
            _SYSTEMS[key] = _execute(self.source, key)
        return _SYSTEMS[key]


def _execute(source: str, key: str) -> DAESystem:
    """Run the generated module (our own code generator's output, never model text) and build its system."""
    filename = f"<mphlang-worker:{key}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    namespace: dict = {"__name__": f"mphlang_worker_{key[:12]}"}
    exec(compile(source, filename, "exec"), namespace)  # noqa: S102 - generated from the checked AST
    return namespace["make_system"](source)


def run_once(system: DAESystem, settings: RunSettings, params: dict):
    """One simulation with `params` over the study's settings: a SimulationResult."""
    return simulate(system, settings.t0, settings.t1, solver=settings.solver, rtol=settings.rtol,
                    atol=settings.atol, interval=settings.interval, points=settings.points,
                    params={**settings.params, **params}, inputs=settings.inputs,
                    simplified=system.simplified)


def run_record(system: DAESystem, settings: RunSettings, params: dict, criteria: dict) -> dict:
    """{criterion: value, ..., "status", "message", "seconds"} of one run; failures are recorded."""
    start = time.perf_counter()
    values = {name: math.nan for name in criteria}
    try:
        result = run_once(system, settings, params)
        status, message = result.status, result.message
        if status != "failed":
            values = evaluate_all(criteria, result)
    except (CriterionError, ArithmeticError, ValueError, KeyError, IndexError, TypeError) as exc:
        status, message = "failed", f"{type(exc).__name__}: {exc}"
    return {**values, "status": status, "message": message, "seconds": time.perf_counter() - start}


def _run_chunk(payload: bytes | None, chunk: list[tuple[int, dict]]) -> list[tuple[int, dict]]:
    """Worker side: the records of a chunk of (index, params) runs; `payload` None means the one
    `_install` put into this process (a process pool sends it once per worker, not per chunk)."""
    compiled, settings, criteria = _unpack(payload)
    system = compiled.system()
    return [(index, run_record(system, settings, params, criteria)) for index, params in chunk]


_PAYLOADS: dict = {}  # per process: the unpickled payload of the running study, by its hash


def _install(payload: bytes) -> None:
    """Process-pool initializer: the study's payload, unpickled once in this worker."""
    _PAYLOADS.clear()
    _PAYLOADS[None] = pickle.loads(payload)


def _unpack(payload: bytes | None) -> tuple:
    if payload is None:
        return _PAYLOADS[None]
    key = hash(payload)
    if key not in _PAYLOADS:
        _PAYLOADS.clear()
        _PAYLOADS[key] = pickle.loads(payload)
    return _PAYLOADS[key]


def _dumps(value) -> bytes:
    """Pickle, with cloudpickle when it is installed (criteria and inputs may be lambdas)."""
    try:
        import cloudpickle
    except ImportError:
        cloudpickle = None
    try:
        return cloudpickle.dumps(value) if cloudpickle is not None else pickle.dumps(value)
    except (pickle.PicklingError, TypeError, AttributeError) as exc:
        raise ValueError(f"the study cannot be sent to worker processes: {exc}; give criteria and inputs as "
                         "text or module-level functions (or install cloudpickle), or use workers=1") from None


def _start_context():
    """fork while this process runs one thread (quick, and a script needs no `__main__` guard);
    else forkserver (forking a process with threads, a Dask client's say, can deadlock), or spawn."""
    import multiprocessing
    import threading

    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def _chunks(items: list, parts: int) -> list[list]:
    size = max(1, math.ceil(len(items) / max(parts, 1)))
    return [items[k:k + size] for k in range(0, len(items), size)]


def default_workers() -> int:
    """Every core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class RunPool:
    """Runs of one compiled model, in order of submission: serial, process pool or Dask.

    `workers=1` runs in this process on `system`; `scheduler` (an address, or a
    `dask.distributed.Client`) sends chunks of runs to a Dask cluster; otherwise a local process
    pool of `workers` processes (default: every core). Use as a context manager, or `close()`.
    """

    def __init__(self, compiled: CompiledSource, settings: RunSettings, criteria: dict,
                 workers: int | None = None, scheduler=None, system: DAESystem | None = None):
        self.compiled, self.settings, self.criteria = compiled, settings, criteria
        self.system = system
        self.workers = default_workers() if workers is None else max(int(workers), 1)
        self.scheduler = scheduler
        self._pool = self._client = self._own_client = None
        self._payload: bytes | None = None
        self._remote_payload = None

    def __enter__(self) -> "RunPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def kind(self) -> str:
        """'dask', 'processes' or 'serial'."""
        if self.scheduler is not None:
            return "dask"
        return "processes" if self.workers > 1 else "serial"

    def map(self, param_sets: Iterable[dict], progress: Callable | None = None) -> list[dict]:
        """The record of each parameter set, in order; progress(done, total) after each chunk."""
        items = list(enumerate(param_sets))
        if not items:
            return []
        kind = self.kind
        if kind == "serial":
            return self._serial(items, progress)
        if self._payload is None:
            self._payload = _dumps((self.compiled, self.settings, self.criteria))
        chunks = _chunks(items, self._parallelism() * TASKS_PER_WORKER)
        records: list[dict | None] = [None] * len(items)
        for done in (self._dask(chunks) if kind == "dask" else self._processes(chunks)):
            for index, record in done:
                records[index] = record
            if progress is not None:
                progress(sum(r is not None for r in records), len(items))
        return records

    def _serial(self, items, progress) -> list[dict]:
        system = self.system if self.system is not None else self.compiled.system()
        records = []
        for index, params in items:
            records.append(run_record(system, self.settings, params, self.criteria))
            if progress is not None:
                progress(index + 1, len(items))
        return records

    def _parallelism(self) -> int:
        if self.kind == "dask":
            return max(len(self._dask_client().scheduler_info().get("workers", {})), 1)
        return self.workers

    def _processes(self, chunks):
        if self._pool is None:  # the payload goes to each worker once, by the initializer
            self._pool = ProcessPoolExecutor(self.workers, mp_context=_start_context(), initializer=_install,
                                             initargs=(self._payload,))
        pending = {self._pool.submit(_run_chunk, None, chunk) for chunk in chunks}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                yield future.result()

    def _dask_client(self):
        if self._client is None:
            try:
                from dask.distributed import Client
            except ImportError:
                raise ValueError("a Dask scheduler needs dask.distributed: pip install -e \".[dask]\"") from None
            if isinstance(self.scheduler, Client):
                self._client = self.scheduler
            else:
                self._client, self._own_client = Client(self.scheduler), True
        return self._client

    def _dask(self, chunks):
        from dask.distributed import as_completed

        client = self._dask_client()
        if self._remote_payload is None:  # the compiled model travels once to each worker
            self._remote_payload = client.scatter(self._payload, broadcast=True, hash=False)
        futures = [client.submit(_run_chunk, self._remote_payload, chunk, pure=False) for chunk in chunks]
        for future in as_completed(futures):
            yield future.result()

    def close(self) -> None:
        """Shut the process pool down (and a Dask client this pool opened)."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None
        if self._own_client and self._client is not None:
            self._client.close()
        self._client = self._remote_payload = None


def grid(values: dict[str, list]) -> list[dict]:
    """Every combination of the values (the first name varies slowest)."""
    names = list(values)
    arrays = np.meshgrid(*[np.asarray(values[n], float) for n in names], indexing="ij")
    return [dict(zip(names, (float(a.flat[k]) for a in arrays))) for k in range(arrays[0].size)] if names else []


def zipped(values: dict[str, list]) -> list[dict]:
    """Run k takes the k-th value of every list (the lists must be equally long)."""
    lengths = {len(v) for v in values.values()}
    if len(lengths) > 1:
        raise ValueError(f"design 'zip' needs lists of one length, got lengths {sorted(lengths)}")
    names = list(values)
    return [dict(zip(names, (float(values[n][k]) for n in names))) for k in range(lengths.pop() if lengths else 0)]


def latin_hypercube(bounds: dict[str, tuple[float, float]], samples: int, seed: int | None = None) -> list[dict]:
    """`samples` points of a Latin hypercube in the box `bounds` (scipy.stats.qmc.LatinHypercube)."""
    from scipy.stats import qmc

    if samples < 1:
        raise ValueError(f"a Latin hypercube needs at least one sample, got {samples}")
    names = list(bounds)
    unit = qmc.LatinHypercube(d=len(names), rng=seed).random(samples)
    lo = np.array([bounds[n][0] for n in names], float)
    hi = np.array([bounds[n][1] for n in names], float)
    points = lo + unit * (hi - lo)
    return [dict(zip(names, map(float, row))) for row in points]
