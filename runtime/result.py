"""`SimulationResult`: named trajectories, solver statistics and timings; CSV, MAT v4, pandas, plots."""

from __future__ import annotations

import csv
import html
import os
from dataclasses import dataclass, field

import numpy as np

STATUSES = ("success", "failed", "terminated", "interrupted")  # the values `status` can take


@dataclass
class SimulationResult:
    """The outcome of one simulation; trajectories are kept up to `t_reached` even on failure.

    `names` lists every variable: the components of y, the outputs (aliases and derived
    variables) and the parameters, each once, in that order.
    """

    t: np.ndarray
    """Output times, increasing."""
    names: list[str]
    """Every variable that `result[name]` accepts."""
    trajectories: np.ndarray
    """Shape (number of time-varying variables, len(t)): y components, then outputs."""
    trajectory_names: list[str]
    """Names of the rows of `trajectories`."""
    param_names: list[str]
    params: np.ndarray
    """Parameter values used in this run."""
    status: str = "success"
    message: str = ""
    t_reached: float = 0.0
    stats: dict = field(default_factory=dict)
    """Solver counters: nfev, njev, nlu, steps, rejected, events, ..."""
    timings: dict = field(default_factory=dict)
    """Seconds per stage (compile stages filled by the caller, `initialize`, `integrate`)."""
    events: list = field(default_factory=list)
    """(time, description) of each located event."""
    descriptions: dict = field(default_factory=dict)
    """Optional description per variable name (written to the MAT file)."""

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, not {self.status!r}")
        self._row = {name: i for i, name in enumerate(self.trajectory_names)}
        self._param = {name: i for i, name in enumerate(self.param_names)}

    @property
    def success(self) -> bool:
        return self.status == "success"

    def __getitem__(self, name: str) -> np.ndarray:
        """The trajectory of `name` over `t` (a parameter as a constant array)."""
        if name == "time":
            return self.t
        if name in self._row:
            return self.trajectories[self._row[name]]
        if name in self._param:
            return np.full(len(self.t), self.params[self._param[name]])
        raise KeyError(f"no variable {name!r} in the result; known: {', '.join(self.names[:20])}"
                       + (" ..." if len(self.names) > 20 else ""))

    def __contains__(self, name: str) -> bool:
        return name == "time" or name in self._row or name in self._param

    def final(self, name: str) -> float:
        """The value of `name` at the last output time."""
        return float(self[name][-1])

    # ---- readers and writers ------------------------------------------------------------------
    @classmethod
    def read(cls, path: str | os.PathLike) -> "SimulationResult":
        """A result file written by `to_csv` or `to_mat` (or a Dymola / OpenModelica v4 file).

        CSV: the first column must be `time`; every other column becomes a trajectory (a CSV
        cannot tell parameters from constant variables). MAT: block-1 variables become
        parameters, block-2 ones trajectories. Raises ValueError for a file of another shape.
        """
        path = os.fspath(path)
        if path.lower().endswith(".mat"):
            t, names, rows, param_names, params = _read_mat_columns(path)
        else:
            t, names, rows = _read_csv_columns(path)
            param_names, params = [], np.zeros(0)
        return cls(t=t, names=names + param_names, trajectories=rows, trajectory_names=names,
                   param_names=param_names, params=params, t_reached=float(t[-1]) if len(t) else 0.0)

    def to_csv(self, path) -> None:
        """Comma-separated: a header `time,<names>`, then one row per output time (full precision).

        Names with a comma or a quote (array elements such as `a[1,2]`) are quoted as in RFC 4180.
        `path` may be an open text file (`sys.stdout`).
        """
        columns = np.vstack([self.t[None, :], self.trajectories, np.repeat(self.params[:, None],
                                                                            len(self.t), axis=1)])
        header = ",".join(_csv_field(name) for name in ["time"] + self.trajectory_names + self.param_names)
        # an interrupted run says so in a last comment line (readers skip `#` lines: np.loadtxt, pandas comment="#")
        footer = f"# interrupted at t={self.t_reached:.10g}" if self.status == "interrupted" else ""
        np.savetxt(path, columns.T, delimiter=",", header=header, footer=footer, comments="", fmt="%.17g")

    def to_mat(self, path: str | os.PathLike) -> None:
        """The Dymola / OpenModelica v4 result layout ("binTrans"), readable by DyMat and OMPython.

        Aclass = [Atrajectory, 1.1, , binTrans]; `name` and `description` are char matrices with
        one variable per column; `dataInfo` (4 x nvar) gives [block, signed 1-based column,
        0, -1]; `data_1` holds time bounds and parameters, `data_2` time and trajectories,
        one variable per row.
        """
        all_names = ["time"] + self.param_names + self.trajectory_names
        info = np.zeros((4, len(all_names)), dtype=np.int32)
        info[:, 0] = [0, 1, 0, -1]
        n_par = len(self.param_names)
        for i in range(n_par):
            info[:, 1 + i] = [1, i + 2, 0, 0]
        for i in range(len(self.trajectory_names)):
            info[:, 1 + n_par + i] = [2, i + 2, 0, -1]
        t_bounds = [self.t[0], self.t[-1]] if len(self.t) else [0.0, 0.0]
        data_1 = np.vstack([np.asarray(t_bounds)[None, :], np.repeat(self.params[:, None], 2, axis=1)])
        data_2 = np.vstack([self.t[None, :], self.trajectories])
        descriptions = [self.descriptions.get(name, "") for name in all_names]
        import scipy.io  # here: only .mat files need it, and it costs start-up time

        scipy.io.savemat(path, {
            "Aclass": _char_matrix(["Atrajectory", "1.1", "", "binTrans"]),
            "name": np.ascontiguousarray(_char_matrix(all_names).T),
            "description": np.ascontiguousarray(_char_matrix(descriptions).T),
            "dataInfo": info,
            "data_1": data_1,
            "data_2": data_2,
        }, format="4")

    def to_pandas(self):
        """A pandas DataFrame indexed by time, one column per variable (pandas imported lazily)."""
        import pandas as pd  # optional dependency, only for this method

        data = {name: self[name] for name in self.trajectory_names + self.param_names}
        return pd.DataFrame(data, index=pd.Index(self.t, name="time"))

    def plot(self, names: list[str] | str, file: str | os.PathLike | None = None):
        """Plot `names` against time; saves to `file` when given. Returns the matplotlib Figure."""
        import matplotlib  # optional dependency, only for this method

        if file is not None or not os.environ.get("DISPLAY"):
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        names = [names] if isinstance(names, str) else list(names)
        fig, ax = plt.subplots()
        for name in names:
            ax.plot(self.t, self[name], label=name)
        ax.set_xlabel("time")
        ax.legend()
        ax.grid(True)
        if file is not None:
            fig.savefig(file)
        return fig

    # ---- summaries ----------------------------------------------------------------------------
    def summary(self) -> str:
        """One line: status, time reached, steps and seconds."""
        stats = "".join(f"; {k}={v}" if i == 0 else f", {k}={v}" for i, (k, v) in enumerate(self.stats.items()))
        seconds = sum(self.timings.values())
        text = (f"{self.status}: t = {self.t_reached:.6g}, {len(self.t)} points, "
                f"{len(self.names)} variables{stats}; {seconds:.3g} s")
        return text + (f"; {self.message}" if self.message else "")

    def __repr__(self) -> str:
        return f"<SimulationResult {self.summary()}>"

    def _repr_html_(self) -> str:
        rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{html.escape(str(v))}</td></tr>"
                       for k, v in {**self.stats, **{f"{k} [s]": f"{v:.3g}" for k, v in self.timings.items()}}.items())
        return (f"<b>SimulationResult</b>: {html.escape(self.status)}, t reached {self.t_reached:.6g}, "
                f"{len(self.t)} points, {len(self.names)} variables"
                + (f"<br>{html.escape(self.message)}" if self.message else "")
                + f"<table>{rows}</table>")


def _csv_field(name: str) -> str:
    """`name` as one CSV field: quoted, with quotes doubled, if it holds a comma or a quote."""
    if "," in name or '"' in name:
        return '"' + name.replace('"', '""') + '"'
    return name


def _char_matrix(strings: list[str]) -> np.ndarray:
    """Strings as a rows-of-characters matrix, padded with blanks (MAT v4 text)."""
    width = max([len(s) for s in strings] + [1])
    return np.array([list(s.ljust(width)) for s in strings], dtype="U1")


def _read_csv_columns(path: str) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(t, names, rows) of a CSV result: header `time,<names>` (RFC 4180 quoting), then numbers."""
    with open(path, newline="") as handle:
        header = next(csv.reader(handle), [])
    if not header or header[0].strip() != "time":
        raise ValueError(f"{path}: not a result file (the first column must be `time`)")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if table.size == 0:
        table = np.zeros((0, len(header)))
    if table.shape[1] != len(header):
        raise ValueError(f"{path}: {len(header)} names in the header but {table.shape[1]} columns of data")
    return table[:, 0].copy(), [name.strip() for name in header[1:]], table[:, 1:].T.copy()


def _read_mat_columns(path: str):
    """(t, trajectory names, rows, parameter names, parameter values) of a v4 result file."""
    try:
        import scipy.io

        mat = scipy.io.loadmat(path, chars_as_strings=False)
        names = ["".join(col).rstrip() for col in mat["name"].T]
        info = mat["dataInfo"]
    except (KeyError, ValueError, OSError) as exc:
        raise ValueError(f"{path}: not a result file ({exc})") from exc
    t, traj, rows, param_names, params = None, [], [], [], []
    for i, name in enumerate(names):
        block, column = int(info[0, i]), int(info[1, i])
        data = mat[f"data_{block if block else 2}"]
        values = np.sign(column) * data[abs(column) - 1]
        if name == "time":
            t = values if block != 1 else t
        elif block == 1:
            param_names.append(name)
            params.append(float(values[0]))
        else:
            traj.append(name)
            rows.append(values)
    if t is None:
        raise ValueError(f"{path}: not a result file (no `time` variable)")
    t = np.asarray(t, float)
    rows_array = np.array([np.broadcast_to(r, t.shape) for r in rows], float).reshape(len(rows), len(t))
    return t, traj, rows_array, param_names, np.asarray(params, float)


def read_mat(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a v4 result file written by `to_mat` (or Dymola / OpenModelica) into {name: values}."""
    import scipy.io

    mat = scipy.io.loadmat(path, chars_as_strings=False)
    names = ["".join(col).rstrip() for col in mat["name"].T]
    info = mat["dataInfo"]
    out = {}
    for i, name in enumerate(names):
        block, column = int(info[0, i]), int(info[1, i])
        data = mat[f"data_{block if block else 2}"]
        values = np.sign(column) * data[abs(column) - 1]
        out[name] = values
    return out
