"""Monte Carlo sweeps over uncertain parameters: samples in Python (hsuv.uncertainty), runs in the
C++ batch (``_core.run_batch``: a thread pool, GIL released), optionally on a Dask cluster.

    >>> import hsuv
    >>> df = hsuv.montecarlo("paper-fig3", n=2000, seed=1)          # the scenario's own spread
    >>> (df.verdict == "tracked").mean(), df.max_e1_after.quantile(0.95)

Determinism: run i's parameters depend only on (seed, i) ("random") or (seed, n, i) ("lhs"),
and the C++ batch writes run i from row i alone, so the table is bit-identical for any thread
count, any chunk size, locally or on Dask, and a run reproduced alone equals its row through the
same engine: ``reproduce_row`` (a batch of one row, the engine of the sweep) bit for bit; the
config of ``reproduce_run`` re-run with ``Simulator.run`` bit for bit with either engine (the
lanes kernel, the default "auto" when the scenario is vectorisable and no grid is asked for,
runs the same equations: see docs/montecarlo.md).
"""
from __future__ import annotations

import math
import sys
import time
import types
from collections import namedtuple
from typing import Mapping

import numpy as np

from . import _core
from ._validate import InputTypeError, MAX_THREADS, check_memory, integer, shown, vector
from .uncertainty import Uncertainty, parse_uncertainty

__all__ = ["montecarlo", "run_batch", "success_rate", "reproduce_run", "reproduce_row", "MonteCarloPlan", "Trajectories", "STATE_NAMES",
           "DEFAULT_TRAJECTORY_COLUMNS"]

STATE_NAMES = ("v", "alpha", "omega", "theta", "x0", "y0")
DEFAULT_TRAJECTORY_COLUMNS = ("theta", "theta_c", "e1", "delta_e", "v")
_TARGET_TASK_SECONDS = 5.0  # a Dask task should last seconds, not microseconds


def _require_pandas():
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError("hsuv.montecarlo returns a pandas DataFrame: pip install 'hsuv[sweep]' "
                          "(or pip install pandas)") from None
    return pd


class Trajectories(namedtuple("Trajectories", ["grid", "columns", "data"])):
    """Runs on the common grid: ``data[i, k, c]`` is column ``columns[c]`` of run i at ``grid[k]``
    (NaN after a run stopped or for a failed run)."""
    __slots__ = ()

    def column(self, name: str) -> np.ndarray:
        """(n_runs, n_grid) array of one column."""
        return self.data[:, :, list(self.columns).index(name)]

    @property
    def theta_error(self) -> np.ndarray:
        """theta - theta_c [rad], (n_runs, n_grid)."""
        return self.column("theta") - self.column("theta_c")

    def to_xarray(self, table=None):
        """An xarray DataArray ``run x t x column`` with the units of the columns; ``table``
        (the DataFrame of the same sweep) adds its columns as coordinates of ``run``."""
        from .files import trajectories_to_xarray

        return trajectories_to_xarray(self, table)

    def __repr__(self) -> str:
        n, g = self.data.shape[0], len(self.grid)
        span = f"t = {self.grid[0]:g} .. {self.grid[-1]:g} s" if g else "no grid"
        return f"Trajectories({n} runs x {g} times ({span}) x columns {list(self.columns)})"

    def _repr_html_(self) -> str:
        import html

        return f"<pre>{html.escape(repr(self))}</pre>"


# ------------------------------------------------------------------------------------------------
def run_batch(config, names, values, num_threads=None, grid=None, trajectory_columns=None, engine="auto",
              progress=None) -> dict:
    """The C++ batch with friendly inputs: ``values`` becomes a C-contiguous float64 (N, p) array
    (a 1-D array with one name is one column). Raises ValueError for unknown names or a config
    holding Python callables. num_threads None = all cores. engine: "auto" (default: the lanes
    kernel, vectorised across runs, when the scenario is vectorisable and no grid is asked for,
    ~4x faster per core; else the scalar path), "scalar" (Simulator.run per run) or "lanes"
    (ValueError with the reason if the scenario is not vectorisable); ``result["engine"]`` says
    which ran. Row i is bit-identical to the same row alone (a batch of one, ``reproduce_row``)
    and, on either engine, to the single run of its config (the kernel runs the same equations).
    progress: None or a callable ``progress(n_finished)``, called on this thread about every
    20 ms while the batch runs (an exception it raises stops the batch and is raised here)."""
    names = [str(n) for n in names]
    try:
        v = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputTypeError(f"values must be an (n_runs, {len(names)}) array of numbers, got "
                        f"{type(values).__name__}") from None
    if v.ndim == 1 and len(names) == 1:
        v = v[:, None]
    if v.ndim == 1 and len(names) == 0:
        v = v.reshape(-1, 0)
    if v.ndim != 2 or v.shape[1] != len(names):
        raise ValueError(f"values must have shape (n_runs, {len(names)}) for names {names} (got {v.shape})")
    v = np.ascontiguousarray(v)
    nt = thread_count(num_threads)
    g = [] if grid is None else vector(np.ravel(grid) if isinstance(grid, np.ndarray) else grid, "grid").tolist()
    cols = None if trajectory_columns is None else [str(c) for c in trajectory_columns]
    if progress is not None and not callable(progress):
        raise InputTypeError(f"progress must be None or a callable progress(n_finished), got {type(progress).__name__}")
    return _core.run_batch(config, names, v, num_threads=nt, grid=g, trajectory_columns=cols, engine=str(engine),
                           progress=progress)


# ------------------------------------------------------------------------------------------------
class _ConfigSource:
    """A raw ScenarioConfig sent to Dask workers (it pickles field by field)."""

    def __init__(self, config):
        self._config = config

    def config(self):
        return _core.copy_config(self._config)


class _ScenarioSource:
    """What a Dask worker needs to rebuild the config: the scenario's data (a plain dict, small
    and readable in a sweep's manifest). The file is read on the client, so workers need only hsuv."""

    def __init__(self, data: dict, source):
        self.data, self.source = data, source

    def config(self):
        from .scenario import Scenario
        return Scenario(self.data, source=self.source).config


def _resolve(scenario, overrides=None):
    """(config, uncertainty table, label, shippable source or None) of a name, path, Scenario
    or ScenarioConfig."""
    if isinstance(scenario, _core.ScenarioConfig):
        if overrides:
            raise ValueError("overrides apply to a scenario name, path or Scenario, not to a ScenarioConfig")
        return scenario, None, "config", None
    from .scenario import Scenario, load_scenario
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario, overrides=overrides)
    elif overrides:
        scenario = scenario.with_overrides(overrides)
    try:  # the settings that rebuild the live config (an in-place edit included) on a worker
        source = _ScenarioSource(scenario.settings(), scenario.source)
    except ValueError:  # an edit no file can say: runs locally only
        source = None
    return scenario.config, scenario.uncertainty, scenario.name, source


class MonteCarloPlan:
    """A resolved sweep: the base config, the uncertainty, n and seed; ``samples(start, stop)``
    gives rows start..stop-1 of the parameter matrix (chunk-invariant)."""

    def __init__(self, scenario, uncertainty=None, n: int = 1000, seed: int = 0, overrides=None):
        self.config, table, self.label, self.source = _resolve(scenario, overrides)
        self.uncertainty: Uncertainty = parse_uncertainty(table if uncertainty is None else uncertainty)
        self.n, self.seed = integer(n, "n", lo=0), seed
        self.names = self.uncertainty.names
        self.nominal = self.uncertainty.nominal(self.config)
        self._lhs_cache = None
        self.uncertainty.sample(self.config, 0, seed)  # validates the seed now

    def check_memory(self, grid_points: int = 0, columns: int = 0, what: str = "montecarlo",
                     coarser: str = "a coarser grid") -> None:
        """ValueError before any run when the table (and the trajectories on a grid of
        grid_points times and columns columns) of n runs would not fit in memory."""
        p, m = len(self.names), len(_core.Metrics.names())
        per_run = 2 * 8 * (p + m + 8) + 128  # the rows, then their concatenation (x 2), messages
        per_run += 2 * 8 * grid_points * columns
        if self.uncertainty.sampling == "lhs":
            per_run += 24 * p  # the whole set's uniforms and normals, generated at once
        on_grid = f" on a grid of {float(grid_points):.3g} times" if grid_points else ""
        check_memory(f"{what} of n = {self.n} runs{on_grid}", float(self.n) * per_run,
                     "use fewer runs" + (f" or {coarser}" if grid_points else ""))

    def samples(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        stop = self.n if stop is None else stop
        if self.uncertainty.whole_set:  # a design (LHS, Sobol, Halton): generated once, then sliced
            if self._lhs_cache is None:
                self._lhs_cache = self.uncertainty.sample(self.config, self.n, self.seed)
            return np.ascontiguousarray(self._lhs_cache[start:stop])
        return self.uncertainty.sample(self.config, self.n, self.seed, start, stop)

    def attrs(self) -> dict:
        return {"scenario": self.label, "n": self.n, "seed": int(self.seed), "sampling": self.uncertainty.sampling,
                "uncertainty": self.uncertainty.to_dict(), "nominal": dict(self.nominal)}


def thread_count(num_threads) -> int:
    """num_threads checked: None (all cores) is 0, else an integer in [0, MAX_THREADS]."""
    return 0 if num_threads is None else integer(num_threads, "num_threads", lo=0, hi=MAX_THREADS)


def chunk_size_of(chunk_size):
    """chunk_size checked: None (automatic) or an integer >= 1."""
    return None if chunk_size is None else integer(chunk_size, "chunk_size", lo=1)


def chunk_bounds(n: int, chunk_size: int) -> list:
    """[(start, stop), ...] of the chunks of n runs."""
    chunk_size = max(1, int(chunk_size))
    return [(s, min(n, s + chunk_size)) for s in range(0, n, chunk_size)]


def frame_of(names, values, result, start: int = 0):
    """The DataFrame rows of one batch: run, verdict, verdict_reason, sampled parameters,
    metrics, final state, status, message."""
    pd = _require_pandas()
    n = values.shape[0]
    cols = {"run": np.arange(start, start + n, dtype=np.int64)}
    cols["verdict"] = list(result["verdict"])
    cols["verdict_reason"] = list(result["verdict_reason"])
    for j, name in enumerate(names):
        cols[name] = values[:, j]
    for j, name in enumerate(result["metric_names"]):
        if name != "status":  # the int status below also covers runs that failed
            cols[name] = result["metrics"][:, j]
    for j, s in enumerate(STATE_NAMES):
        cols[f"final_{s}"] = result["final_state"][:, j]
    cols["status"] = np.asarray(result["status"], dtype=np.int64)
    cols["message"] = list(result["messages"])
    return pd.DataFrame(cols)


def _run_chunk_task(source, names, values, num_threads, grid, columns, engine="auto"):
    """One Dask task: one C++ batch call over a chunk (module level, so it pickles)."""
    cfg = source.config()
    return run_batch(cfg, names, values, num_threads=num_threads, grid=grid, trajectory_columns=columns, engine=engine)


def _progress(total, enabled, desc):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # the bar is cosmetic: run without it
        return None
    return tqdm(total=total, desc=desc, unit="run")


def _seconds_per_run(config, engine="scalar") -> float:
    t0 = time.perf_counter()
    run_batch(config, [], np.empty((1, 0)), num_threads=1, engine=engine)
    return max(time.perf_counter() - t0, 1e-4)


def auto_chunk_size(config, n: int, workers: int, target_seconds: float = _TARGET_TASK_SECONDS,
                    engine: str = "scalar") -> int:
    """Runs per Dask task: about target_seconds of work (a timed nominal run), but at least two
    tasks per worker thread when n is small."""
    per_run = _seconds_per_run(config, engine)
    by_time = max(1, math.ceil(target_seconds / per_run))
    by_balance = max(1, math.ceil(n / max(1, 2 * workers)))
    return int(min(by_time, by_balance))


def montecarlo(scenario, uncertainty=None, n: int = 1000, seed: int = 0, num_threads=None, client=None,
               chunk_size=None, progress: bool = True, grid=None, trajectory_columns=None, overrides=None,
               engine: str = "auto", controller=None, num_workers=None):
    """Monte Carlo over the scenario's uncertain parameters.

    scenario: a shipped name, a .toml path, a Scenario or a ``_core.ScenarioConfig`` (no
    spread of its own). uncertainty: None (the scenario's ``[uncertainty]`` table), a dict in that
    format, or an Uncertainty. num_threads: C++ threads per batch call (None: all cores locally,
    1 per Dask task). client: a dask.distributed Client: chunks of ``chunk_size`` runs (default:
    ~5 s of work per task) run as one C++ batch call per task; the result is identical to the
    local one. Locally the sweep is one C++ batch call (the progress bar fed from it while it
    runs); a ``chunk_size`` splits it into calls of that many runs (the same table). grid: output
    times [s] for trajectories; then ``(DataFrame, Trajectories)`` is
    returned instead of the DataFrame. engine: "auto" (default: the vectorised lanes kernel when the
    scenario allows it and no grid is asked for, ~4x faster per core; else the scalar path),
    "scalar" or "lanes" (see ``run_batch``). The two engines agree to ~1e-12 relative, not bit for
    bit; a row is reproduced bit for bit by ``reproduce_row`` with the same engine. ``hsuv sweep``
    stores trajectories, so it runs the scalar engine: compare it with ``engine="scalar"``.

    Columns: run, verdict ("tracked", "lost_tracking", "saturated", "tumbled", "diverged",
    "stalled", "failed"; the judge of single runs, by the scenario's [verdict] bounds),
    verdict_reason (in words), the sampled parameters (by their names), the metrics (radians,
    seconds; see hsuv._core.Metrics), final_<state>, status (IntegrationStatus as int, -1 = the
    run failed) and message. ``success_rate(df)`` is the fraction of runs judged tracked. ``df.attrs`` holds seed, n, sampling, the uncertainty and the nominal values.

    controller: your own controller instead of the scenario's law (hsuv.own_controller): an
    object with ``evaluate(inp, xc)``, a factory ``callable(config) -> controller`` called per run
    with the run's config, or ``"module:factory"``. The plant, the samples (the same as for the
    built-in law with this seed: a paired comparison) and the verdicts are the scenario's; the
    runs go through ``Simulator.run`` in this process (``num_workers`` 1, the default) or in
    ``num_workers`` worker processes, chunks of ``chunk_size`` runs (default: about four per
    worker, at most 16). The table is the same for any worker count. A controller that raises or
    returns a non-finite command fails its run only (status -1, verdict "failed", the reason).
    ``num_threads``, ``client`` and ``engine="lanes"`` do not apply to it and are refused.
    """
    if controller is not None:
        return _montecarlo_own(scenario, uncertainty, n, seed, num_threads, client, chunk_size, progress, grid,
                               trajectory_columns, overrides, engine, controller, num_workers)
    if num_workers is not None:
        raise ValueError("num_workers sets the worker processes of a Python controller (controller=...); the "
                         "scenario's own law runs on C++ threads: use num_threads")
    plan = MonteCarloPlan(scenario, uncertainty, n, seed, overrides)
    want_traj = grid is not None
    cols = list(DEFAULT_TRAJECTORY_COLUMNS if trajectory_columns is None else trajectory_columns)
    g = None if grid is None else vector(np.ravel(grid) if isinstance(grid, np.ndarray) else grid, "grid")
    chunk_size = chunk_size_of(chunk_size)
    plan.check_memory(0 if g is None else g.size, len(cols) if want_traj else 0)
    if client is None:
        # Locally the whole sweep is one batch call by default: the C++ pool schedules every run
        # (no idle cores between chunks or at each chunk's tail) and reports its progress.
        threads = _core.batch_thread_count(thread_count(num_threads), max(plan.n, 1))
        size = chunk_size if chunk_size else max(plan.n, 1)
    else:
        threads = 1 if num_threads is None else thread_count(num_threads)
        workers = sum(client.nthreads().values()) or 1
        size = chunk_size if chunk_size else auto_chunk_size(plan.config, plan.n, workers, engine=engine)
    bounds = chunk_bounds(plan.n, size)
    results = [None] * len(bounds)
    samples = None
    bar = _progress(plan.n, progress, f"montecarlo {plan.label}")
    try:
        if client is None:
            samples = [plan.samples(a, b) for a, b in bounds]  # drawn once: the table reuses them
            for k, (a, b) in enumerate(bounds):
                report = None
                if bar is not None:
                    def report(done, start=bar.n):
                        bar.update(start + done - bar.n)
                results[k] = run_batch(plan.config, plan.names, samples[k], threads,
                                       g if want_traj else None, cols if want_traj else None, engine=engine,
                                       progress=report)
                if bar is not None:
                    bar.update(b - bar.n)
        else:
            results = _run_on_dask(client, plan, bounds, threads, g, cols if want_traj else None, bar, engine)
    finally:
        if bar is not None:
            bar.close()
    return _assemble(plan, bounds, results, want_traj, samples)


def _montecarlo_own(scenario, uncertainty, n, seed, num_threads, client, chunk_size, progress, grid,
                    trajectory_columns, overrides, engine, controller, num_workers):
    """montecarlo() with the user's controller (see there): the same plan, run by ControllerRuns."""
    from .own_controller import ControllerRuns, check_grid, default_chunk_size, worker_count

    refused = [f"{name} {shown(value)}" for name, value, given in (
        ("num_threads", num_threads, num_threads is not None), ("client", client, client is not None),
        ("engine", engine, str(engine) not in ("auto", "scalar"))) if given]
    if refused:
        raise ValueError(f"{refused[0]} does not apply to a Python controller (controller=...): it runs through "
                         "Simulator.run, in this process or in num_workers worker processes")
    workers = 1 if num_workers is None else worker_count(num_workers)
    plan = MonteCarloPlan(scenario, uncertainty, n, seed, overrides)
    want_traj = grid is not None
    cols = list(DEFAULT_TRAJECTORY_COLUMNS if trajectory_columns is None else trajectory_columns)
    g = None if grid is None else vector(np.ravel(grid) if isinstance(grid, np.ndarray) else grid, "grid")
    if g is not None:
        check_grid(g, plan.config.options.t_end)
    chunk_size = chunk_size_of(chunk_size)
    plan.check_memory(0 if g is None else g.size, len(cols) if want_traj else 0)
    bounds = chunk_bounds(plan.n, chunk_size or default_chunk_size(plan.n, workers))
    results = [None] * len(bounds)
    bar = None
    with ControllerRuns(plan.config, plan.names, controller, workers, g, cols if want_traj else None) as runs:
        bar = _progress(plan.n, progress, f"montecarlo {plan.label} ({runs.name})")
        try:
            for k, values, result in runs.map((k, plan.samples(a, b)) for k, (a, b) in enumerate(bounds)):
                results[k] = result
                if bar is not None:
                    bar.update(values.shape[0])
        finally:
            if bar is not None:
                bar.close()
    out = _assemble(plan, bounds, results, want_traj)
    df = out[0] if want_traj else out
    df.attrs["controller"] = runs.label
    return out


def _run_on_dask(client, plan, bounds, threads, grid, cols, bar, engine="auto"):
    try:
        from dask.distributed import as_completed
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError("client= needs dask.distributed: pip install 'hsuv[dask]'") from None
    source = client.scatter(plan.source if plan.source is not None else _ConfigSource(plan.config), broadcast=True)
    g = None if grid is None else grid.tolist()
    futures = {}
    for k, (a, b) in enumerate(bounds):
        f = client.submit(_run_chunk_task, source, plan.names, plan.samples(a, b), threads, g, cols, engine,
                          pure=False)
        futures[f] = (k, b - a)
    results = [None] * len(bounds)
    for f in as_completed(list(futures)):
        k, count = futures[f]
        results[k] = f.result()
        if bar is not None:
            bar.update(count)
    return results


def _warn_if_out_of_range(df, hydrodynamics) -> None:
    """One RangeWarning for the runs of a table that left the linear hydrodynamics' range."""
    if "max_alpha" not in df or len(df) == 0:
        return
    from .model import LINEAR_ALPHA_RANGE, warn_if_out_of_range

    alpha = df["max_alpha"].to_numpy(dtype=float)
    outside = alpha > LINEAR_ALPHA_RANGE
    if outside.any():
        warn_if_out_of_range(alpha[outside].max(), hydrodynamics, runs=f" in {int(outside.sum())} of {len(df)} runs")


def _assemble(plan, bounds, results, want_traj, samples=None):
    """The table (and trajectories) of the chunks' results; samples: the chunks' parameter rows
    if still at hand (else drawn again: the same values)."""
    pd = _require_pandas()
    if results:
        if samples is None:
            samples = [plan.samples(a, b) for a, b in bounds]
        frames = [frame_of(plan.names, v, r, a) for (a, b), v, r in zip(bounds, samples, results)]
        df = frames[0] if len(frames) == 1 else pd.concat(frames, ignore_index=True)
    else:
        empty = run_batch(plan.config, plan.names, np.empty((0, len(plan.names))), 1)
        df = frame_of(plan.names, np.empty((0, len(plan.names))), empty, 0)
    df.attrs.update(plan.attrs())
    _warn_if_out_of_range(df, plan.config.model.hydrodynamics)
    if not want_traj:
        return df
    if results:
        data = np.concatenate([r["trajectories"] for r in results], axis=0)
        traj = Trajectories(np.asarray(results[0]["grid"]), tuple(results[0]["trajectory_columns"]), data)
    else:
        traj = Trajectories(np.empty(0), (), np.empty((0, 0, 0)))
    return df, traj


def success_rate(df) -> float:
    """The fraction of runs whose verdict is ``tracked`` (``completed`` for open-loop runs): no
    other verdict counts as a success. NaN for an empty table."""
    verdict = np.asarray(df["verdict"], dtype=str)
    return float(np.isin(verdict, ("tracked", "completed")).mean()) if verdict.size else math.nan


def verdict_counts(df) -> str:
    """One line: the success rate (tracked runs only) and the count of every verdict seen."""
    verdict = np.asarray(df["verdict"], dtype=str)
    n = verdict.size
    kinds, counts = np.unique(verdict, return_counts=True)
    rest = ", ".join(f"{k} {c}" for k, c in zip(kinds, counts) if k not in ("tracked", "completed"))
    ok = int(np.isin(verdict, ("tracked", "completed")).sum())
    rate = f"{100.0 * ok / n:.1f} %" if n else "n/a"
    return f"success rate {rate} ({ok} of {n} runs tracked)" + (f"; {rest}" if rest else "")


def reproduce_run(scenario, run: int, uncertainty=None, n: int = 1000, seed: int = 0,
                  overrides=None) -> _core.ScenarioConfig:
    """The config of run ``run`` of a sweep, alone (its parameters applied): for re-running and
    plotting one row of the table (``hsuv.scenario.run_config(cfg)``, the scalar path: bit for bit
    the row of an engine="scalar" sweep, ~1e-12 relative to a lanes row; ``reproduce_row`` gives
    the row itself through the sweep's engine)."""
    plan = MonteCarloPlan(scenario, uncertainty, n, seed, overrides)
    run = integer(run, "run")
    if not 0 <= run < plan.n:
        raise ValueError(f"run must be in [0, {plan.n}) (got {run})")
    cfg = _core.copy_config(plan.config)  # never change the caller's config
    for name, value in zip(plan.names, plan.samples(run, run + 1)[0]):
        cfg.set_parameter(name, float(value))
    return cfg


def reproduce_row(scenario, run: int, uncertainty=None, n: int = 1000, seed: int = 0, overrides=None,
                  engine: str = "auto"):
    """Row ``run`` of ``montecarlo(scenario, uncertainty, n, seed, overrides=overrides,
    engine=engine)`` computed alone (a batch of one row through the same engine, the same
    parameter names and values): a one-row DataFrame bit-identical to ``df.loc[[run]]`` for either
    engine (for the lanes engine this is LanesKernel::run_one of the C++ side)."""
    plan = MonteCarloPlan(scenario, uncertainty, n, seed, overrides)
    run = integer(run, "run")
    if not 0 <= run < plan.n:
        raise ValueError(f"run must be in [0, {plan.n}) (got {run})")
    values = plan.samples(run, run + 1)
    df = frame_of(plan.names, values, run_batch(plan.config, plan.names, values, 1, engine=engine), run)
    df.attrs.update(plan.attrs())
    return df


class _MonteCarloModule(types.ModuleType):
    """hsuv.montecarlo is this module and, called, the function montecarlo(): both
    ``hsuv.montecarlo("paper-fig3", n=100)`` and ``hsuv.montecarlo.run_batch`` work."""

    def __call__(self, *args, **kwargs):
        return montecarlo(*args, **kwargs)


sys.modules[__name__].__class__ = _MonteCarloModule
