"""Run files: CSV, NPZ and parquet that carry the units of every column, hsuv's version, the
scenario and the verdict, and ``load_run`` that reads any of the three back.

    >>> res.write("run.parquet")              # or .csv / .npz (Trajectory.write)
    >>> back = hsuv.load_run("run.parquet")   # same columns, metadata, verdict and events

Every file holds the same three parts (docs/files.md):

- the columns, float64 (``regime`` as an integer in CSV), written exactly: CSV values use the
  shortest text that reads back to the same double (``0.003``, not ``0.0030000000000000001``);
- the metadata, string values: ``verdict``, ``verdict_reason``, ``status``, ``message``, the
  step counts and, for a scenario run, ``scenario``, ``scenario_source``, ``scenario_toml`` (the
  resolved scenario, every setting explicit), ``controller``, ``label``, ``undefined_columns``
  and ``metrics`` (JSON), plus ``hsuv_version``;
- ``units`` (one per column; empty for a code such as ``regime`` or a quantity without a single
  SI unit such as ``lyapunov``) and ``events`` (JSON: name, t, state, direction).
"""
from __future__ import annotations

import json
import math
import os
import re

import numpy as np

from ._files import atomic_write
from .trajectory import Trajectory

__all__ = ["UNITS", "column_unit", "load_run", "write_run", "check_output_path", "StoredRun", "Event"]

UNITS = {
    "t": "s", "v": "m/s", "alpha": "rad", "omega": "rad/s", "theta": "rad", "x0": "m", "y0": "m",
    "theta_c": "rad", "z1r": "rad", "z2r": "rad/s", "e1": "rad", "e2": "rad/s", "s": "rad/s",
    "delta_e": "rad", "delta_e_cmd": "rad", "sigma": "1", "regime": "", "lyapunov": "",
}
"""The unit of each log column (SI, radians). ``sigma`` is a fraction; ``regime`` a code
(0 submerged, 1 crossing, 2 air); ``lyapunov`` and the controller states (``phihat_*``) mix units."""

SUFFIXES = (".csv", ".npz", ".parquet")
_FILE_KEYS = ("hsuv_version", "units", "events")  # written by the files, not part of metadata()
_PLAIN = re.compile(r"[^\s\"](?:[^\n\r]*[^\s])?")


def column_unit(name: str) -> str:
    return UNITS.get(name, "")


class Event:
    """A surface event read from a file (the fields of a SurfaceEvent)."""

    __slots__ = ("name", "t", "state", "direction")

    def __init__(self, name, t, state, direction):
        self.name, self.t, self.state, self.direction = str(name), float(t), np.asarray(state, dtype=float), int(direction)

    def __eq__(self, other):
        return (isinstance(other, Event) and (self.name, self.t, self.direction) == (other.name, other.t, other.direction)
                and np.array_equal(self.state, other.state, equal_nan=True))

    def __reduce__(self):
        return Event, (self.name, self.t, self.state, self.direction)

    def __repr__(self):
        return f"Event(name={self.name!r}, t={self.t!r})"


def as_event(e) -> Event:
    return e if isinstance(e, Event) else Event(e.name, e.t, np.asarray(e.state, dtype=float), e.direction)


def _events_json(events) -> str:
    return json.dumps([{"name": e.name, "t": float(e.t), "state": np.asarray(e.state, dtype=float).tolist(),
                        "direction": int(e.direction)} for e in events])


def _events_from_json(text: str) -> list:
    return [Event(d["name"], d["t"], d["state"], d["direction"]) for d in json.loads(text or "[]")]


def check_output_path(path) -> str:
    """The suffix of a run file to write (".csv", ".npz" or ".parquet"), checked before a run:
    ValueError for another suffix, ImportError naming the extra when parquet has no pyarrow."""
    suffix = os.path.splitext(str(path))[1].lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"a run file must end in .csv, .npz or .parquet, got {str(path)!r}")
    if suffix == ".parquet":
        _require_pyarrow()
    return suffix


def _require_pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        raise ImportError("parquet files need pyarrow: pip install 'hsuv[sweep]' (or pip install pyarrow)") from None
    return pyarrow


def file_metadata(traj) -> dict:
    """Everything a run file carries besides the columns, as strings."""
    from . import __version__

    meta = {k: str(v) for k, v in traj.metadata().items()}
    meta["hsuv_version"] = __version__
    meta["units"] = json.dumps([traj.units[c] for c in traj.columns])
    meta["events"] = _events_json(traj.events)
    return meta


def _csv_value(value: str) -> str:
    # One line per key: plain text when it reads back as itself, else a JSON string.
    return value if _PLAIN.fullmatch(value) or value == "" else json.dumps(value)


def _csv_read_value(text: str) -> str:
    return json.loads(text) if text.startswith('"') else text


def _csv_cell(name):
    # repr: the shortest decimal text that reads back to the same double
    return (lambda x: str(int(x)) if math.isfinite(x) else repr(x)) if name == "regime" else repr


def write_run(traj, path) -> None:
    """Write a Trajectory or RunResult to a .csv, .npz or .parquet file (by its suffix)."""
    suffix = check_output_path(path)
    meta = file_metadata(traj)
    columns = list(traj.columns)
    data = np.asarray(traj.data, dtype=float)
    # Every format goes through a temporary file renamed over the target: never a truncated file.
    if suffix == ".csv":
        cells = [_csv_cell(c) for c in columns]
        lines = [f"# {k}: {_csv_value(v)}\n" for k, v in meta.items()] + [",".join(columns) + "\n"]
        lines += [",".join(cell(x) for cell, x in zip(cells, row)) + "\n" for row in data.tolist()]
        atomic_write(path, lambda f: f.write("".join(lines).encode("utf-8")))
    elif suffix == ".npz":
        arrays = dict({c: np.array(data[:, i]) for i, c in enumerate(columns)}, columns=np.array(columns, dtype=str),
                      **{k: np.array(v, dtype=str) for k, v in meta.items()})
        atomic_write(path, lambda f: np.savez(f, **arrays))
    else:
        pa = _require_pyarrow()
        import pyarrow.parquet as pq

        units = json.loads(meta["units"])
        fields = [pa.field(c, pa.float64(), metadata={"unit": u}) for c, u in zip(columns, units)]
        table = pa.Table.from_arrays([pa.array(np.ascontiguousarray(data[:, i])) for i in range(len(columns))],
                                     schema=pa.schema(fields, metadata={"hsuv": json.dumps(meta)}))
        atomic_write(path, lambda f: pq.write_table(table, f))


def load_run(path) -> "StoredRun":
    """A run written by ``write`` / ``to_csv`` / ``to_npz`` / ``to_parquet`` (or ``hsuv run --out``),
    read back: the same columns (bit for bit), metadata, verdict and events."""
    path = os.fspath(path)
    suffix = os.path.splitext(path)[1].lower()
    if suffix == ".csv":
        meta, header = {}, None
        with open(path, encoding="utf-8") as f:
            for line in f:
                if line.startswith("#"):
                    key, _, value = line[1:].strip().partition(":")
                    meta[key.strip()] = _csv_read_value(value.strip())
                else:
                    header = line.strip().split(",")
                    break
            rows = [[float(x) for x in line.split(",")] for line in f if line.strip()]
        if header is None:
            raise ValueError(f"{path}: no header row of column names")
        columns, data = header, np.array(rows, dtype=float).reshape(len(rows), len(header))
    elif suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            if "columns" not in z.files:
                raise ValueError(f"{path}: not an hsuv run file (no 'columns' entry)")
            columns = [str(c) for c in z["columns"]]
            data = np.column_stack([z[c] for c in columns]) if columns else np.empty((0, 0))
            meta = {k: str(z[k]) for k in z.files if k not in columns and k != "columns"}
    elif suffix == ".parquet":
        _require_pyarrow()
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        columns = list(table.column_names)
        data = np.column_stack([table.column(c).to_numpy() for c in columns]).astype(float, copy=False)
        raw = (table.schema.metadata or {}).get(b"hsuv")
        meta = json.loads(raw.decode("utf-8")) if raw else {}
    else:
        raise ValueError(f"load_run reads .csv, .npz or .parquet files, got {path!r}")
    if "units" not in meta:
        raise ValueError(f"{path}: not an hsuv run file (no units metadata)")
    return StoredRun(columns, data, meta)


class StoredRun(Trajectory):
    """A run read from a file: named columns like any Trajectory, ``units``, ``events``,
    ``verdict``/``verdict_reason``/``success``, ``metrics`` (when the file has them),
    ``hsuv_version``, and ``scenario`` (rebuilt from the stored resolved TOML)."""

    def __init__(self, columns, data, meta):
        meta = dict(meta)
        units = json.loads(meta.pop("units"))
        self.events = _events_from_json(meta.pop("events", "[]"))
        self.hsuv_version = meta.pop("hsuv_version", "")
        self._all = list(columns)
        self.columns = list(columns)
        self._log = np.ascontiguousarray(data, dtype=float)
        self._result = None
        self._units = dict(zip(columns, units))
        self._meta = meta
        self.status = meta.get("status", "")
        self.message = meta.get("message", "")
        for key in ("n_steps", "n_rejected", "n_rhs"):
            setattr(self, key, int(meta[key]) if meta.get(key, "").lstrip("-").isdigit() else None)
        if "verdict" in meta:
            self.verdict, self.verdict_reason = meta["verdict"], meta.get("verdict_reason", "")
            self.success = meta.get("success", str(self.verdict in ("tracked", "completed"))) == "True"
        self.label = meta.get("label") or meta.get("scenario") or None
        self.controller_name = meta.get("controller") or None
        self.undefined_columns = [c for c in meta.get("undefined_columns", "").split(",") if c]
        self.metrics = json.loads(meta["metrics"]) if meta.get("metrics") else None

    @property
    def units(self) -> dict:
        return dict(self._units)

    def metadata(self) -> dict:
        return dict(self._meta)

    @property
    def scenario(self):
        """The scenario of the run as an hsuv.Scenario (None when the file has none)."""
        text = self._meta.get("scenario_toml")
        if not text:
            return None
        from .scenario import Scenario

        return Scenario.from_toml(text)


# ------------------------------------------------------------------------------------------------
def _require_xarray():
    try:
        import xarray
    except ImportError:
        raise ImportError("to_xarray needs xarray: pip install 'hsuv[xarray]' (or pip install xarray)") from None
    return xarray


def run_to_xarray(traj):
    """A run as an xarray Dataset over ``t`` (units in each variable's attrs)."""
    xr = _require_xarray()
    units = traj.units
    t = np.array(traj["t"]) if "t" in traj.columns else np.arange(len(traj), dtype=float)
    data_vars = {c: ("t", np.array(traj[c]), {"units": units[c]}) for c in traj.columns if c != "t"}
    attrs = {k: v for k, v in traj.metadata().items()}
    attrs["events"] = _events_json(traj.events)
    return xr.Dataset(data_vars, coords={"t": ("t", t, {"units": "s"})}, attrs=attrs)


def trajectories_to_xarray(traj, table=None):
    """Monte Carlo trajectories as an xarray DataArray ``run x t x column`` (units of each
    column in the coordinate's attrs and in ``attrs["units"]``); with the run table of the
    sweep (a DataFrame), its columns (verdict, sampled parameters, metrics) as ``run`` coordinates."""
    xr = _require_xarray()
    n = traj.data.shape[0]
    columns = list(traj.columns)
    units = [column_unit(c) for c in columns]
    coords = {"run": ("run", np.arange(n)), "t": ("t", np.asarray(traj.grid, dtype=float), {"units": "s"}),
              "column": ("column", np.array(columns, dtype=object), {"units": units})}
    if table is not None:
        if len(table) != n:
            raise ValueError(f"the table has {len(table)} rows, the trajectories {n} runs")
        if "run" in table:
            coords["run"] = ("run", np.asarray(table["run"]))
        for name in table.columns:
            if name != "run":
                coords[str(name)] = ("run", np.asarray(table[name]))
    da = xr.DataArray(np.asarray(traj.data), dims=("run", "t", "column"), coords=coords, name="trajectories",
                      attrs={"units": dict(zip(columns, units))})
    return da


def html_summary(obj) -> str:
    """A small HTML table of a run for Jupyter: verdict, status, rows, span, events, columns."""
    import html

    rows = []
    if getattr(obj, "verdict", None) is not None:
        rows.append(("verdict", f"<b>{html.escape(obj.verdict)}</b>: {html.escape(str(obj.verdict_reason))}"))
    label = getattr(obj, "label", None)
    if label:
        rows.append(("label", label))
    rows.append(("status", obj.status + (f" ({obj.message})" if obj.message else "")))
    span = f"{obj._log[0, 0]:g} .. {obj._log[-1, 0]:g} s" if len(obj) else "empty"
    rows.append(("rows", f"{len(obj)}, t = {span}"))
    rows.append(("events", ", ".join(f"{e.name} at {e.t:.4g} s" for e in obj.events) or "none"))
    units = obj.units
    rows.append(("columns", ", ".join(f"{c} [{units[c]}]" if units[c] else c for c in obj.columns)))
    body = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th><td style='text-align:left'>"
                   f"{v if k == 'verdict' else html.escape(str(v))}</td></tr>" for k, v in rows)
    return f"<table><caption style='text-align:left'>{html.escape(type(obj).__name__)}</caption>{body}</table>"
