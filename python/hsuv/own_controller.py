"""Monte Carlo runs of your own Python controller: ``hsuv.montecarlo(scenario, controller=...)``
and ``hsuv sweep SCENARIO --controller module:factory``.

A Python controller cannot run in the C++ batch threads (each call needs the GIL), so these runs
go through ``Simulator.run`` one by one, in this process (``num_workers=1``) or in worker
processes (``concurrent.futures.ProcessPoolExecutor``, "spawn" context), chunk by chunk. The
parameter samples are those of the built-in law's sweep (the same plan: seed, n, sampling), and
each row is computed from the base config and its own samples only, so the table is the same for
any worker count and chunk size, and paired with the built-in law's table of the same seed.

The controller, given as

* an object with ``evaluate(inp, xc)`` (docs/controllers.md): each run starts from a fresh
  ``copy.deepcopy`` of it (what a run does to the object never reaches another run; a C++ law,
  which keeps no state of its own, is shared);
* a factory ``callable(config) -> controller`` (a class counts as one): called once per run with
  a copy of the run's config, its sampled parameters applied (``nominal_model(config)`` is the
  model a law inverts, with the sampled ``vehicle.*`` parameters);
* a string ``"module:factory"`` (``"module:object"`` for a controller object): imported in this
  process and by every worker.

A controller that raises or returns a non-finite command fails its run only: status -1, verdict
"failed", the reason in ``verdict_reason`` and ``message``. Ctrl-C stops the workers.
"""
from __future__ import annotations

import copy
import functools
import importlib
import math
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import threading
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from . import _core
from ._validate import MAX_THREADS, InputTypeError, integer, shown
from .model import nominal_model

__all__ = ["ControllerSource", "ControllerRuns", "nominal_model", "run_one", "run_rows", "check_grid", "default_chunk_size",
           "worker_count"]

_SETTLE_BAND = math.radians(0.2)  # the batch's settle band (BatchOptions::settle_band)
_STATUS = list(_core.Metrics.names()).index("status")
_START_METHOD = "spawn"  # the same on every platform; workers get this process's sys.path


def _import_spec(spec: str):
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"controller {spec!r} must be 'module:factory' (e.g. 'my_laws:make_pid')")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"controller {spec!r}: cannot import module {module_name!r} ({exc}); it must be on "
                         "sys.path (PYTHONPATH) of this process and of the workers") from None
    obj = module
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ValueError(f"controller {spec!r}: module {module_name!r} has no attribute {attr!r}") from None
    return obj


class ControllerSource:
    """What builds the controller of a run: an object, a factory or "module:factory". Picklable
    (to the workers) when the object or factory pickles; a spec string always is."""

    def __init__(self, controller):
        self.spec = controller if isinstance(controller, str) else None
        target = _import_spec(controller) if self.spec is not None else controller
        if isinstance(target, _core.Controller) or (not isinstance(target, type) and hasattr(target, "evaluate")):
            self.kind = "object"
        elif callable(target):
            self.kind = "factory"
        else:
            raise InputTypeError(f"controller must be an object with evaluate(inp, xc), a factory callable(config) "
                                 f"-> controller or a 'module:factory' string, got {shown(target)}")
        self._target = target

    @property
    def label(self) -> str:
        """How the controller is named in a table's attrs and a sweep's manifest."""
        if self.spec is not None:
            return self.spec
        t = self._target
        named = t if self.kind == "factory" else type(t)
        while isinstance(named, functools.partial):  # a factory with bound arguments: its function's name
            named = named.func
        return f"{getattr(named, '__module__', '?')}:{getattr(named, '__qualname__', type(t).__name__)}"

    def build(self, config):
        """The controller of one run (config: the run's, sampled parameters applied)."""
        from .controllers import as_controller

        if self.kind == "factory":
            made = self._target(_core.copy_config(config))  # the factory cannot change the run's plant
            if made is None:
                raise InputTypeError(f"controller factory {self.label} returned None, not a controller")
            return as_controller(made)
        if isinstance(self._target, _core.Controller):
            return self._target
        return as_controller(copy.deepcopy(self._target))

    def check_copies(self) -> None:
        """TypeError now, naming the way out, when each run cannot get its own copy."""
        if self.kind == "object" and not isinstance(self._target, _core.Controller):
            try:
                copy.deepcopy(self._target)
            except Exception as exc:
                raise InputTypeError(f"controller {self.label}: each run starts from a copy of the object, and "
                                     f"copy.deepcopy fails ({type(exc).__name__}: {exc}); give a factory "
                                     "callable(config) -> controller instead") from None

    def payload(self) -> bytes:
        """This source pickled for the workers; TypeError naming the way out if it does not pickle."""
        try:
            return pickle.dumps(self)
        except Exception as exc:
            raise InputTypeError(
                f"controller {self.label} cannot be sent to worker processes ({type(exc).__name__}: {exc}): "
                "define it (or its factory) at the top level of an importable module and pass it or "
                "'module:factory', or use num_workers=1") from None

    def __getstate__(self):
        # a spec is imported again by the worker (its module, not a pickled copy)
        return {"spec": self.spec, "kind": self.kind, "_target": None if self.spec is not None else self._target}

    def __setstate__(self, state):
        self.__dict__.update(state)
        if self.spec is not None:
            self._target = _import_spec(self.spec)


# ------------------------------------------------------------------------------------------------
def _interpolate(log: np.ndarray, grid: np.ndarray, cols: list) -> np.ndarray:
    """The log's columns at the grid times, as the C++ batch does it: linear between the rows
    around each time, the later row at an event (two rows at one time), NaN past the last row."""
    out = np.full((grid.size, len(cols)), np.nan)
    n = log.shape[0]
    if n == 0:
        return out
    t = log[:, 0]
    for k, tg in enumerate(grid):
        if tg < t[0]:
            continue
        r = int(np.searchsorted(t, tg, side="right")) - 1
        if r + 1 >= n:
            if tg == t[r]:
                out[k] = log[r, cols]
            continue
        w = (tg - t[r]) / (t[r + 1] - t[r])
        a, b = log[r, cols], log[r + 1, cols]
        out[k] = a if w == 0.0 else a + w * (b - a)
    return out


def check_grid(grid, t_end: float) -> None:
    """ValueError unless the output times are >= 0, strictly increasing and <= t_end (the
    batch's rules)."""
    g = np.asarray(grid, dtype=np.float64)
    if g.size and (g[0] < 0.0 or not np.all(np.diff(g) > 0.0)):
        raise ValueError("grid must be >= 0 and strictly increasing")
    if g.size and g[-1] > t_end:
        raise ValueError(f"grid (last) must be <= SimulationOptions.t_end {t_end!r}, got {float(g[-1])!r}")


def _failed(reason: str) -> dict:
    return {"status": _core.kBatchRunFailed, "message": reason, "verdict": "failed", "verdict_reason": reason}


def run_one(config, names, row, source: ControllerSource, grid=None, columns=None) -> dict:
    """One row of the table: the run of ``config`` with its parameters set from ``row`` and
    the controller of ``source`` (metrics, final state, status, message, verdict, trajectory).
    Any exception of the run (an invalid sampled config, the controller raising or answering
    with a non-finite command) is that row's failure; KeyboardInterrupt is not caught."""
    cfg = _core.copy_config(config)
    try:
        for name, value in zip(names, row):
            cfg.set_parameter(name, float(value))
        cfg.validate()
    except Exception as exc:  # a sample that makes the config invalid: the batch's message
        return _failed(str(exc))
    try:
        law = source.build(cfg)
        plant = _core.Model(cfg.plant_vehicle, cfg.environment, cfg.model)
        sim = _core.Simulator(plant, law, cfg.reference, cfg.command, cfg.perturbation, cfg.options)
        result = sim.run(cfg.x0)
    except Exception as exc:
        return _failed(f"the controller failed ({source.label}): {type(exc).__name__}: {exc}")
    m = _core.compute_metrics(result, cfg.plant_vehicle.delta_max, _SETTLE_BAND, cfg.verdict.settle_after)
    closed_loop = not isinstance(law, _core.ElevatorSchedule)
    v = _core.judge(m, result.message, cfg.verdict, closed_loop, cfg.options.v_min)
    values = np.asarray(m.values(), dtype=np.float64)
    out = {"metrics": values, "final_state": np.asarray(m.final_state),
           "status": int(values[_STATUS]), "message": result.message, "verdict": v.name, "verdict_reason": v.reason}
    if grid is not None:
        all_cols = list(result.columns)
        missing = [c for c in columns if c not in all_cols]
        if missing:
            return _failed(f"unknown trajectory column {missing[0]!r}: the log has {', '.join(all_cols)}")
        out["trajectory"] = _interpolate(np.asarray(result.log), np.asarray(grid, dtype=np.float64),
                                         [all_cols.index(c) for c in columns])
    return out


def run_rows(config, names, values, source: ControllerSource, grid=None, columns=None) -> dict:
    """The runs of the rows of ``values`` as the C++ batch's result dict (``frame_of`` reads it)."""
    values = np.asarray(values, dtype=np.float64)  # (n, len(names)), as the plan gives them
    n, n_metrics = values.shape[0], len(_core.Metrics.names())
    g = np.empty(0) if grid is None else np.asarray(grid, dtype=np.float64)
    cols = list(columns) if grid is not None else []
    res = {"metric_names": list(_core.Metrics.names()), "metrics": np.full((n, n_metrics), np.nan),
           "final_state": np.full((n, 6), np.nan), "status": np.full(n, _core.kBatchRunFailed, dtype=np.int64),
           "messages": [""] * n, "verdict": ["failed"] * n, "verdict_reason": [""] * n, "grid": g,
           "trajectory_columns": cols, "trajectories": np.full((n, g.size, len(cols)), np.nan), "engine": "python"}
    for i in range(n):
        one = run_one(config, names, values[i], source, grid, cols)
        res["status"][i] = one["status"]
        res["messages"][i], res["verdict"][i], res["verdict_reason"][i] = (
            one["message"], one["verdict"], one["verdict_reason"])
        if "metrics" in one:
            res["metrics"][i], res["final_state"][i] = one["metrics"], one["final_state"]
        if "trajectory" in one:
            res["trajectories"][i] = one["trajectory"]
    return res


# ------------------------------------------------------------------------------------------------
# A worker process: the config, names, controller and grid arrive once (the initializer), the
# chunks carry their samples only.
_WORKER: dict = {}


def _exit_with_parent() -> None:
    """Ends this worker when the process that started it is gone (killed, say): a worker is never
    left behind waiting for chunks."""
    parent = multiprocessing.parent_process()
    if parent is not None:
        multiprocessing.connection.wait([parent.sentinel])
        os._exit(1)


def _worker_init(config_bytes: bytes, source_bytes: bytes, names, grid, columns):
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it stops the pool
    threading.Thread(target=_exit_with_parent, daemon=True).start()
    _WORKER.update(config_bytes=config_bytes, source_bytes=source_bytes, names=names, grid=grid, columns=columns)


def _worker_chunk(values):
    w = _WORKER
    if "source" not in w:  # unpickled in the task, so a failure arrives with its message
        try:
            w["config"] = pickle.loads(w["config_bytes"])
            w["source"] = pickle.loads(w["source_bytes"])
        except Exception as exc:
            raise RuntimeError(f"a worker process cannot load the controller or the scenario "
                               f"({type(exc).__name__}: {exc}): define the controller in an importable module") from None
    return run_rows(w["config"], w["names"], values, w["source"], w["grid"], w["columns"])


def worker_count(num_workers) -> int:
    """num_workers checked: an integer in [1, MAX_THREADS] (1 = in this process)."""
    return integer(num_workers, "num_workers", lo=1, hi=MAX_THREADS)


def default_chunk_size(n: int, workers: int) -> int:
    """Runs per chunk: about four chunks per worker (balance, a live progress bar), at most 16."""
    return int(max(1, min(16, math.ceil(n / max(1, 4 * workers)))))


class ControllerRuns:
    """Chunks of runs with a Python controller, in this process or in worker processes.

    ``map(chunks)`` takes ``[(key, values), ...]`` and yields ``(key, values, result)`` as chunks
    finish (in order in this process; in completion order from the workers: each result depends
    on its own values only). Use it as a context manager: leaving it (Ctrl-C included) stops the
    workers."""

    def __init__(self, config, names, controller, num_workers: int = 1, grid=None, columns=None):
        self.config, self.names = config, list(names)
        self.source = controller if isinstance(controller, ControllerSource) else ControllerSource(controller)
        self.num_workers = worker_count(num_workers)
        self.grid = None if grid is None else np.asarray(grid, dtype=np.float64)
        self.columns = None if grid is None else list(columns)
        self.source.check_copies()
        self._check_nominal()
        self._payload = self.source.payload() if self.num_workers > 1 else None
        self._pool = None

    def _check_nominal(self) -> None:
        """The controller built for the base config and put in a simulator, before any run: a
        factory that does not give a controller, or an unknown trajectory column, is refused now."""
        try:
            law = self.source.build(self.config)
        except InputTypeError:
            raise
        except Exception as exc:
            raise InputTypeError(f"controller {self.source.label}: building it for the scenario's config failed "
                                 f"({type(exc).__name__}: {exc})") from None
        if self.grid is not None:
            cfg = self.config
            sim = _core.Simulator(_core.Model(cfg.plant_vehicle, cfg.environment, cfg.model), law, cfg.reference,
                                  cfg.command, cfg.perturbation, cfg.options)
            unknown = [c for c in self.columns if c not in list(sim.columns)]
            if unknown:
                raise ValueError(f"unknown trajectory column {unknown[0]!r}: the log has {', '.join(sim.columns)}")
        self.label = self.source.label
        self.name = law.name

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close(abort=exc_type is not None)
        return False

    def close(self, abort: bool = False) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if abort:  # Ctrl-C or an error: stop now, do not finish the queued chunks
            processes = list(getattr(pool, "_processes", {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for p in processes:
                if p.is_alive():
                    p.terminate()
            for p in processes:
                p.join(timeout=5)
        else:
            pool.shutdown(wait=True)

    def _start(self, n_chunks: int):
        if self._pool is None:
            ctx = multiprocessing.get_context(_START_METHOD)
            workers = max(1, min(self.num_workers, n_chunks))  # no idle processes
            self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                                             initargs=(pickle.dumps(self.config), self._payload, self.names,
                                                       self.grid, self.columns))
        return self._pool

    def map(self, chunks):
        chunks = list(chunks)
        if self.num_workers == 1:
            for key, values in chunks:
                yield key, values, run_rows(self.config, self.names, values, self.source, self.grid, self.columns)
            return
        if not chunks:
            return
        pool = self._start(len(chunks))
        pending = {pool.submit(_worker_chunk, values): (key, values) for key, values in chunks}
        while pending:
            done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for f in done:
                key, values = pending.pop(f)
                try:
                    result = f.result()
                except BrokenProcessPool:
                    raise RuntimeError(
                        "a worker process stopped abruptly (killed, out of memory, or the main script starts "
                        "the runs without an `if __name__ == \"__main__\":` guard, which the 'spawn' start method "
                        "needs: every worker imports the main script)") from None
                yield key, values, result
