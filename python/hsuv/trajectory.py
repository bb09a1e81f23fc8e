"""Simulation output: named numpy columns over the C++ log (no copy)."""
from __future__ import annotations

import os

import numpy as np

from ._files import atomic_write

PHASES = ("submerged", "crossing", "air")


class Trajectory:
    """A simulation log. Columns are attributes and keys (``traj.theta``, ``traj["theta"]``),
    numpy views on one row-major C++ array (``traj.data``). SI units and radians.

    Attributes: ``columns``, ``data``, ``events`` (list of SurfaceEvent: name, t, state in the
    public order, direction), ``status`` ("success", "stopped_by_system", ...), ``message``
    (why it stopped early), ``ok`` (reached t_end), ``n_steps``, ``n_rejected``, ``n_rhs``;
    ``verdict``, ``verdict_reason`` and ``success`` when the run was judged (hsuv.simulate and
    simulate_closed_loop judge by the default bounds, a RunResult by its scenario's; else None).
    """

    verdict = verdict_reason = success = None

    def __init__(self, result, columns=None, verdict=None):
        self._result = result
        self._all = list(result.columns)
        self._log = result.log
        self.columns = list(columns) if columns is not None else list(self._all)
        missing = [c for c in self.columns if c not in self._all]
        if missing:
            raise ValueError(f"unknown column(s) {missing}")
        self.events = list(result.events)
        self.status = result.status.name
        self.message = result.message
        self.n_steps = result.n_steps
        self.n_rejected = result.n_rejected
        self.n_rhs = result.n_rhs
        if verdict is not None:  # a _core.Verdict
            self.verdict, self.verdict_reason, self.success = verdict.name, verdict.reason, bool(verdict.ok)

    @property
    def ok(self) -> bool:
        return self.status == "success"

    @property
    def data(self) -> np.ndarray:
        """The selected columns as one 2-D array (a view when all columns are selected)."""
        if self.columns == self._all:
            return self._log
        return self._log[:, [self._all.index(c) for c in self.columns]]

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.columns:
            raise KeyError(f"no column {name!r}; columns are {', '.join(self.columns)}")
        col = self._log[:, self._all.index(name)]
        return col.astype(np.int64) if name == "phase" else col

    def __getattr__(self, name: str):
        if name.startswith("_") or name not in self.__dict__.get("columns", ()):
            raise AttributeError(name)
        return self[name]

    def __len__(self) -> int:
        return self._log.shape[0]

    def __contains__(self, name) -> bool:
        return name in self.columns

    def event(self, name: str):
        """The first event called `name`, or None."""
        return next((e for e in self.events if e.name == name), None)

    def to_dict(self) -> dict:
        return {c: np.array(self[c]) for c in self.columns}

    def to_pandas(self):
        """A pandas DataFrame of the columns (pandas is an optional dependency)."""
        import pandas as pd

        return pd.DataFrame(self.to_dict())

    def metadata(self) -> dict:
        """What a written file carries besides the columns (verdict first, when judged)."""
        head = {} if self.verdict is None else {"verdict": self.verdict, "verdict_reason": self.verdict_reason}
        return {**head, "status": self.status, "message": self.message}

    def to_csv(self, path) -> None:
        """Write the columns with a header row of their names, after ``# key: value`` lines of
        the metadata (verdict first; np.loadtxt and pandas' comment="#" skip them). Atomically:
        the file is complete or absent, never truncated."""
        lines = [f"# {k}: {' '.join(str(v).split())}" for k, v in self.metadata().items()]
        table = np.column_stack([self[c] for c in self.columns]) if self.columns else np.empty((len(self), 0))
        atomic_write(path, lambda f: np.savetxt(f, table, delimiter=",", header="\n".join(lines + [",".join(self.columns)]),
                                                comments="", fmt="%.17g"))

    def to_npz(self, path) -> None:
        """The columns, the events and the metadata (string fields: verdict, verdict_reason, ...),
        written atomically (".npz" is appended to a path without it, as numpy.savez does)."""
        path = os.fspath(path)
        if not str(path).endswith(".npz"):
            path = f"{path}.npz"
        arrays = dict(self.to_dict(), event_names=np.array([e.name for e in self.events], dtype=str),
                      event_times=np.array([e.t for e in self.events]),
                      **{k: np.array(v, dtype=str) for k, v in self.metadata().items()})
        atomic_write(path, lambda f: np.savez(f, **arrays))

    def __repr__(self) -> str:
        span = f"t = {self._log[0, 0]:g} .. {self._log[-1, 0]:g} s" if len(self) else "empty"
        return f"Trajectory({len(self)} rows, {span}, status={self.status!r}, events={[e.name for e in self.events]})"
