"""Robust gain tuning: the gains of a law searched over a fixed sample of uncertain plants.

    >>> import hsuv
    >>> res = hsuv.tune("paper-fig3-physical", gains={"controller.c": (2, 20), "controller.k": (2, 30)},
    ...                 objective="success_rate", n=64, seed=0, maxiter=5)
    >>> res.gains, res.before, res.after
    >>> res.validate(n=500, seed=1)          # judged on a held-out sample, not the tuning sample

The uncertainty sample (the scenario's ``[uncertainty]`` table or the one given) is drawn once;
every candidate runs on that same sample (common random numbers), so two candidates differ by
their gains only and the search does not chase sampling noise. A whole generation of candidates
(population x runs rows) goes through one C++ batch call (the lanes engine when the scenario is
vectorisable). The search is scipy's differential evolution: derivative-free (a success rate
is piecewise constant, a percentile of max |e1| is non-smooth in the gains), global (a
population over the box rather than one descent path), bounded by construction, and
deterministic for a seed. See docs/tuning.md.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import types
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from . import _core
from ._validate import integer, number
from .montecarlo import MonteCarloPlan, frame_of, run_batch, success_rate, thread_count, verdict_counts

__all__ = ["tune", "TuneResult", "Validation", "OBJECTIVES"]

LOG_VERSION = 1


def _p95_max_e1_after_exit(df) -> float:
    """95th percentile of max |e1| after the exit [rad]; a run that stopped early, never exited
    or has a non-finite value counts as infinitely bad (a failure never improves the statistic)."""
    e = np.asarray(df["max_e1_after"], dtype=float).copy()
    e[(np.asarray(df["status"]) != 0) | ~np.isfinite(e)] = np.inf
    return float(np.quantile(e, 0.95, method="higher")) if e.size else math.nan


def _p95_max_e1_settled(df) -> float:
    """95th percentile of max |e1| in the verdict's settling window [rad] (failures: infinite)."""
    e = np.asarray(df["max_e1_settled"], dtype=float).copy()
    e[(np.asarray(df["status"]) != 0) | ~np.isfinite(e)] = np.inf
    return float(np.quantile(e, 0.95, method="higher")) if e.size else math.nan


# name: (statistic of the table, "max" or "min")
OBJECTIVES = {
    "success_rate": (success_rate, "max"),
    "p95_max_e1_after_exit": (_p95_max_e1_after_exit, "min"),
    "p95_max_e1_settled": (_p95_max_e1_settled, "min"),
}
"""The named objectives: success_rate (fraction of runs judged tracked, maximised),
p95_max_e1_after_exit and p95_max_e1_settled (radians, minimised). A callable
``f(table) -> float`` is minimised."""


def _objective(objective):
    """(name, statistic, sense) of a named objective or a callable."""
    if callable(objective):
        return getattr(objective, "__qualname__", type(objective).__name__), objective, "min"
    if isinstance(objective, str) and objective in OBJECTIVES:
        return (objective,) + OBJECTIVES[objective]
    raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)} or a callable(table) -> float "
                     f"(got {objective!r})")


def _law_fields(config) -> set | None:
    """The field names of the settings of the scenario's law (nested settings included), or None
    for a kind without settings (open loop, a Python controller)."""
    kind = config.controller.kind.name
    law = next((entry for entry in _core.control_laws if entry["kind"] == kind), None)
    if law is None:
        return None
    names, stack = set(), [getattr(config.controller, law["settings_member"])]
    while stack:
        settings = stack.pop()
        for name, value, *_ in settings.fields():
            names.add(name)
            if hasattr(value, "fields"):
                stack.append(value)
    return names


def _check_gains(gains, config, sampled) -> dict:
    if not isinstance(gains, Mapping) or not gains:
        raise ValueError(f"gains must be a non-empty mapping {{name: (low, high)}} (got {gains!r})")
    known = set(_core.parameter_names())
    fields = _law_fields(config)
    out = {}
    for name, bounds in gains.items():
        if name not in known:
            close = [n for n in _core.parameter_names() if n.split(".")[-1] == str(name).split(".")[-1]]
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise ValueError(f"gains: unknown parameter name {name!r}{hint}; names are listed by "
                             "hsuv._core.parameter_names()")
        if name.startswith("controller."):
            kind = config.controller.kind.name
            if fields is None or name.split(".", 1)[1] not in fields:
                raise ValueError(f"gains: {name!r} is not a setting of the scenario's law {kind!r}"
                                 + (f" (its settings: {', '.join(sorted(fields))})" if fields else ""))
        if name in sampled:
            raise ValueError(f"gains: {name!r} is also drawn by the uncertainty; a tuned gain cannot be uncertain")
        try:
            low, high = bounds
        except (TypeError, ValueError):
            raise ValueError(f"gains[{name!r}] must be a pair (low, high) (got {bounds!r})") from None
        low, high = number(low, f"gains[{name!r}] low"), number(high, f"gains[{name!r}] high")
        if not low < high:
            raise ValueError(f"gains[{name!r}]: low must be < high (got low = {low!r}, high = {high!r})")
        out[str(name)] = (low, high)
    return out


def _slice(result: dict, a: int, b: int) -> dict:
    """Rows a..b-1 of a run_batch result."""
    out = dict(result)
    for key in ("metrics", "final_state"):
        out[key] = result[key][a:b]
    for key in ("status", "messages", "verdict", "verdict_reason"):
        out[key] = list(result[key])[a:b]
    if len(result.get("trajectories", ())):
        out["trajectories"] = result["trajectories"][a:b]
    return out


def _tables(plan, samples, gain_names, candidates, num_threads, engine, grid=None, columns=None):
    """One batch call over every candidate x every row of the sample: the run tables (one per
    candidate, the gain columns included) and, with a grid, each candidate's trajectories."""
    n, k = samples.shape[0], len(candidates)
    names = list(plan.names) + list(gain_names)
    values = np.empty((k * n, len(names)))
    for c, gains in enumerate(candidates):
        values[c * n:(c + 1) * n, :samples.shape[1]] = samples
        values[c * n:(c + 1) * n, samples.shape[1]:] = gains
    result = run_batch(plan.config, names, values, num_threads, grid, columns, engine=engine)
    tables, trajectories = [], []
    for c in range(k):
        part = _slice(result, c * n, (c + 1) * n)
        tables.append(frame_of(names, values[c * n:(c + 1) * n], part))
        if grid is not None:
            from .montecarlo import Trajectories
            trajectories.append(Trajectories(np.asarray(result["grid"]), tuple(result["trajectory_columns"]),
                                             part["trajectories"]))
    return tables, trajectories, result["engine"]


@dataclass
class Validation:
    """The scenario's gains and the tuned gains on one held-out sample (n, seed)."""
    n: int
    seed: int
    objective: str
    before: float
    after: float
    success_before: float
    success_after: float
    table_before: object = field(repr=False)
    table_after: object = field(repr=False)
    trajectories_before: object = field(default=None, repr=False)
    trajectories_after: object = field(default=None, repr=False)

    def summary(self) -> str:
        return (f"held-out sample n = {self.n}, seed = {self.seed}\n"
                f"  scenario's gains: {self.objective} = {self.before:.6g}; {verdict_counts(self.table_before)}\n"
                f"  tuned gains:      {self.objective} = {self.after:.6g}; {verdict_counts(self.table_after)}")


@dataclass
class TuneResult:
    """What ``tune`` found. ``before`` / ``after``: the objective at the scenario's gains and at
    the best gains, on the tuning sample; ``history``: every evaluated candidate in order
    ({"gains", "objective", "success_rate", "cached": not simulated then, a repeat or from the
    log}); ``evaluations``: distinct candidates simulated, ``resumed``: distinct candidates taken
    from the resume log."""
    scenario: str
    objective: str
    sense: str
    gains: dict
    initial_gains: dict
    bounds: dict
    before: float
    after: float
    success_before: float
    success_after: float
    evaluations: int
    resumed: int
    generations: int
    n: int
    seed: int
    engine: str
    message: str
    history: list = field(repr=False)
    _plan: object = field(default=None, repr=False)
    _statistic: Callable = field(default=None, repr=False)
    _threads: int = field(default=0, repr=False)
    _engine_request: str = field(default="auto", repr=False)

    def config(self):
        """A copy of the scenario's config with the best gains set."""
        cfg = _core.copy_config(self._plan.config)
        for name, value in self.gains.items():
            cfg.set_parameter(name, float(value))
        return cfg

    def validate(self, n: int | None = None, seed: int | None = None, grid=None, trajectory_columns=None,
                 engine: str | None = None) -> Validation:
        """The scenario's gains and the tuned gains on a fresh sample of the same uncertainty:
        ``seed`` (default: the tuning seed + 1) must differ from the tuning seed, so the check is
        not made on the sample the gains were tuned on. n defaults to the tuning n. ``grid``
        (times [s]) adds the trajectories of both (the scalar engine; for envelope plots)."""
        n = self.n if n is None else integer(n, "n", lo=1)
        seed = self.seed + 1 if seed is None else seed
        if integer(seed, "seed", lo=0) == self.seed:
            raise ValueError(f"validate: seed must differ from the tuning seed ({self.seed}); the gains were "
                             "tuned on that sample, so it is no held-out check")
        plan = MonteCarloPlan(_core.copy_config(self._plan.config), self._plan.uncertainty, n, seed)
        names = list(self.gains)
        candidates = [[self.initial_gains[g] for g in names], [self.gains[g] for g in names]]
        eng = (self._engine_request if grid is None else "scalar") if engine is None else engine
        cols = None
        if grid is not None:
            from .montecarlo import DEFAULT_TRAJECTORY_COLUMNS
            cols = list(DEFAULT_TRAJECTORY_COLUMNS if trajectory_columns is None else trajectory_columns)
        tables, traj, _ = _tables(plan, plan.samples(), names, candidates, self._threads, eng, grid, cols)
        return Validation(n, int(seed), self.objective, float(self._statistic(tables[0])),
                          float(self._statistic(tables[1])), success_rate(tables[0]), success_rate(tables[1]),
                          tables[0], tables[1], *(traj if traj else (None, None)))

    def summary(self) -> str:
        width = max(len(g) for g in self.gains)
        lines = [f"tuned {self.scenario}: {self.objective} {self.before:.6g} -> {self.after:.6g} on the tuning "
                 f"sample (n = {self.n}, seed = {self.seed}); success rate {100 * self.success_before:.1f} % -> "
                 f"{100 * self.success_after:.1f} %",
                 f"  {self.evaluations} candidates simulated ({self.evaluations * self.n} runs, engine "
                 f"{self.engine}), {self.resumed} from the log, {self.generations} generation{'s' if self.generations != 1 else ''}: "
                 f"{self.message}"]
        for g in self.gains:
            lo, hi = self.bounds[g]
            lines.append(f"  {g:<{width}}  {self.initial_gains[g]:.6g} -> {self.gains[g]:.6g}   in [{lo:g}, {hi:g}]")
        return "\n".join(lines)


# ------------------------------------------------------------------------------------------------
class _Log:
    """The resumable log: a JSON-lines file, a header (what tuning this is) then one line per
    evaluated candidate. A line is written whole and flushed to disk before the next batch."""

    def __init__(self, path, fingerprint: str, header: dict):
        self.path, self.fingerprint, self.header = path, fingerprint, header
        self._file = None

    @staticmethod
    def read(path, fingerprint) -> dict:
        """{gain values tuple: entry} of the log at path (ValueError if it is another tuning's)."""
        entries = {}
        try:
            with open(path, encoding="utf-8") as f:
                lines = f.read().splitlines()
        except FileNotFoundError:
            raise ValueError(f"resume: log file {str(path)!r} does not exist") from None
        if not lines:
            return entries
        try:
            head = json.loads(lines[0])
        except ValueError:
            raise ValueError(f"resume: {str(path)!r} is not a tuning log (its first line is no JSON header)") from None
        if not isinstance(head, dict) or head.get("hsuv_tune") != LOG_VERSION:
            raise ValueError(f"resume: {str(path)!r} is not a tuning log of this version")
        if head.get("fingerprint") != fingerprint:
            raise ValueError(f"resume: {str(path)!r} logs another tuning (scenario, uncertainty, n, seed, gains, "
                             "objective or engine differ); give a new log file")
        for line in lines[1:]:
            try:
                entry = json.loads(line)
                key = tuple(float(v) for v in entry["x"])
                float(entry["objective"])
            except (ValueError, KeyError, TypeError):  # a line cut by a kill: recomputed
                continue
            entries[key] = entry
        return entries

    def open(self):
        exists = os.path.exists(self.path) and os.path.getsize(self.path) > 0
        if exists:
            _Log.read(self.path, self.fingerprint)  # the same tuning, or ValueError
            with open(self.path, "rb") as f:  # a line cut by a kill: end it so the next line parses
                f.seek(-1, os.SEEK_END)
                cut = f.read(1) != b"\n"
        self._file = open(self.path, "a", encoding="utf-8")
        if not exists:
            self._write(dict(self.header, hsuv_tune=LOG_VERSION, fingerprint=self.fingerprint))
        elif cut:
            self._file.write("\n")

    def _write(self, obj):
        self._file.write(json.dumps(obj) + "\n")

    def append(self, entries):
        for e in entries:
            self._write(e)
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self):
        if self._file is not None:
            self._file.close()
            self._file = None


def _fingerprint(plan, gain_names, objective_name, engine) -> str:
    data = plan.source.data if plan.source is not None else None
    nominal = [float(plan.config.get_parameter(p)) for p in _core.parameter_names()]
    blob = json.dumps({"scenario": data, "label": plan.label, "parameters": nominal,
                       "uncertainty": plan.uncertainty.to_dict(), "n": plan.n, "seed": int(plan.seed),
                       "gains": list(gain_names), "objective": objective_name, "engine": engine},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


def _progress(total, enabled, desc):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # the bar is cosmetic: tune without it
        return None
    return tqdm(total=total, desc=desc, unit="candidate")


def tune(scenario, gains: Mapping, uncertainty=None, objective="success_rate", n: int = 64, seed: int = 0,
         maxiter: int = 10, popsize: int = 8, tol: float = 0.01, mutation=(0.5, 1.0), recombination: float = 0.7,
         overrides=None, num_threads=None, engine: str = "auto", log=None, resume=None,
         progress: bool = True) -> TuneResult:
    """Searches ``gains`` {parameter name: (low, high)} (names of ``_core.parameter_names()``,
    e.g. "controller.c", "controller.k", "controller.gamma", "controller.kp": settings of the
    scenario's law) for the best ``objective`` over n runs of the uncertainty (the scenario's
    ``[uncertainty]`` table, or ``uncertainty``) drawn once from ``seed``.

    objective: "success_rate" (maximised), "p95_max_e1_after_exit", "p95_max_e1_settled"
    (radians, minimised) or a callable(table) -> float (minimised) taking the run table of a
    candidate (the columns of ``hsuv.montecarlo``). Differential evolution
    (scipy.optimize.differential_evolution) with ``maxiter`` generations of ``popsize`` x
    len(gains) candidates (the scenario's own gains are one of the first generation when inside
    the bounds), ``tol``, ``mutation``, ``recombination`` as in scipy; no gradient polish.
    log: a JSON-lines file that gets every evaluated candidate; resume: a log to take evaluated
    candidates from (True: the ``log`` file, when it exists), so a stopped tuning restarts
    without recomputing them (the same arguments give the same candidates). Returns a
    TuneResult; judge it with ``result.validate(n, seed=another)`` on a held-out sample.
    """
    try:
        from scipy.optimize import differential_evolution
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError("hsuv.tune needs scipy: pip install 'hsuv[sweep]' (or pip install scipy)") from None
    obj_name, statistic, sense = _objective(objective)
    plan = MonteCarloPlan(scenario, uncertainty, integer(n, "n", lo=1), seed, overrides)
    bounds = _check_gains(gains, plan.config, set(plan.names))
    names = list(bounds)
    maxiter = integer(maxiter, "maxiter", lo=0)
    popsize = integer(popsize, "popsize", lo=1)
    tol = number(tol, "tol")
    if tol < 0:
        raise ValueError(f"tol must be >= 0 (got {tol!r})")
    if engine not in ("auto", "scalar", "lanes"):
        raise ValueError(f"engine must be auto, scalar or lanes (got {engine!r})")
    threads = thread_count(num_threads)
    plan.check_memory(what="tune")
    samples = plan.samples()
    initial = {g: float(plan.config.get_parameter(g)) for g in names}
    fingerprint = _fingerprint(plan, names, obj_name, engine)

    cache = {}
    if resume is True:
        resume = log if (log is not None and os.path.exists(log)) else None
    if resume is not None:
        cache = _Log.read(resume, fingerprint)
    writer = None
    if log is not None:
        writer = _Log(log, fingerprint, {"scenario": plan.label, "n": plan.n, "seed": int(plan.seed),
                                         "objective": obj_name, "gains": {g: list(b) for g, b in bounds.items()}})
        writer.open()

    history, counts, engines = [], {"evaluations": 0, "resumed": 0}, set()
    from_log = set(cache)
    to_loss = (lambda v: -v) if sense == "max" else (lambda v: v)

    def evaluate(candidates):
        """The objective of each candidate (list of gain vectors), from the log or in one batch."""
        keys = [tuple(float(v) for v in x) for x in candidates]
        # scipy maps x0 to [0, 1] and back: the scenario's own gains return within an ulp or two
        keys = [start_key if np.allclose(k, start_key, rtol=1e-12, atol=0.0) else k for k in keys]
        todo = [k for k in dict.fromkeys(keys) if k not in cache]
        if todo:
            tables, _, used = _tables(plan, samples, names, [list(k) for k in todo], threads, engine)
            engines.add(used)
            fresh = []
            for k, table in zip(todo, tables):
                returned = statistic(table)
                try:
                    value = float(returned)
                except (TypeError, ValueError):
                    value = math.nan
                if math.isnan(value):
                    raise ValueError(f"objective {obj_name!r} returned {returned!r} for gains {dict(zip(names, k))}; "
                                     "it must be a number (inf for the worst), not NaN")
                cache[k] = {"x": list(k), "objective": value, "success_rate": success_rate(table)}
                fresh.append(cache[k])
            counts["evaluations"] += len(todo)
            if writer is not None:
                writer.append(fresh)
        out = []
        for k in keys:
            entry = cache[k]
            cached = k not in todo
            if k in from_log:
                counts["resumed"] += 1
                from_log.discard(k)
            history.append({"gains": dict(zip(names, k)), "objective": entry["objective"],
                            "success_rate": entry["success_rate"], "cached": cached})
            out.append(entry["objective"])
        if bar is not None:
            bar.update(len(keys))
        return out

    def vectorised(x):  # scipy hands the population as (len(names), S)
        x = np.atleast_2d(np.asarray(x, dtype=float).T if np.ndim(x) == 2 else x)
        return np.array([to_loss(v) for v in evaluate(list(x))])

    lo = np.array([bounds[g][0] for g in names])
    hi = np.array([bounds[g][1] for g in names])
    x_init = np.array([initial[g] for g in names])
    inside = bool(np.all((x_init >= lo) & (x_init <= hi)))
    start_key = tuple(float(v) for v in x_init)
    pop = popsize * len(names)
    bar = _progress(pop * (maxiter + 1) + 1, progress, f"tune {plan.label}")
    try:
        before = evaluate([x_init])[0]
        options = dict(maxiter=maxiter, popsize=popsize, tol=tol, mutation=mutation, recombination=recombination,
                       polish=False, vectorized=True, updating="deferred", x0=x_init if inside else None,
                       init="latinhypercube")
        import inspect  # scipy < 1.15 names the generator seed
        seed_key = "rng" if "rng" in inspect.signature(differential_evolution).parameters else "seed"
        options[seed_key] = np.random.default_rng(seed)
        de = differential_evolution(vectorised, list(zip(lo, hi)), **options)
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
    best_key = tuple(float(v) for v in de.x)  # a member of the population: evaluated already
    if best_key not in cache:
        evaluate([de.x])
    best_entry = cache[best_key]
    before_entry = cache[start_key]
    if to_loss(before_entry["objective"]) <= to_loss(best_entry["objective"]):  # nothing better found
        best_key, best_entry = tuple(float(v) for v in x_init), before_entry
    return TuneResult(scenario=plan.label, objective=obj_name, sense="maximised" if sense == "max" else "minimised",
                      gains=dict(zip(names, best_key)), initial_gains=initial, bounds=bounds,
                      before=before, after=best_entry["objective"], success_before=before_entry["success_rate"],
                      success_after=best_entry["success_rate"], evaluations=counts["evaluations"],
                      resumed=counts["resumed"], generations=int(de.nit), n=plan.n, seed=int(plan.seed),
                      engine=",".join(sorted(engines)) or "none (all from the log)", message=str(de.message),
                      history=history, _plan=plan, _statistic=statistic, _threads=threads, _engine_request=engine)


# ------------------------------------------------------------------------------------------------
# hsuv tune (the subcommand's parser and its action; cli.py adds them)
def add_cli(subparsers):
    """Adds the ``tune`` subcommand to an argparse subparsers object; dispatch with main(args)."""
    t = subparsers.add_parser("tune", help="tune a law's gains over the scenario's uncertainty (differential evolution)",
                              description="Searches the gains of the scenario's law for the best objective over a "
                                          "fixed sample of its uncertainty, then checks the result on a held-out sample.")
    t.add_argument("scenario", help="shipped scenario name or path of a .toml file")
    t.add_argument("--gain", dest="gains", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="a gain and its search interval (repeatable), e.g. --gain controller.c=2:10")
    t.add_argument("--objective", default="success_rate", choices=tuple(OBJECTIVES),
                   help="what to optimise (default success_rate, maximised; the p95 ones are minimised)")
    t.add_argument("--n", type=int, default=64, help="runs in the tuning sample (default 64)")
    t.add_argument("--seed", type=int, default=0, help="seed of the tuning sample and of the search (default 0)")
    t.add_argument("--maxiter", type=int, default=10, help="generations of differential evolution (default 10)")
    t.add_argument("--popsize", type=int, default=8, help="candidates per generation per gain (default 8)")
    t.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scenario setting (repeatable)")
    t.add_argument("--uncertainty", metavar="FILE",
                   help="TOML file with an [uncertainty] table (default: the scenario's own)")
    t.add_argument("--log", metavar="FILE", help="JSON-lines log of every candidate; rerun with the same "
                   "arguments to resume from it")
    t.add_argument("--validate-n", type=int, default=None,
                   help="runs of the held-out check (default: --n; 0 skips the check)")
    t.add_argument("--validate-seed", type=int, default=None, help="seed of the held-out check (default: --seed + 1)")
    t.add_argument("--threads", type=int, help="C++ threads per batch call (default: all cores)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(func=main)
    return t


def _parse_gain(text: str):
    name, eq, interval = text.partition("=")
    low, colon, high = interval.partition(":")
    if not eq or not colon:
        raise ValueError(f"--gain must be NAME=LOW:HIGH, e.g. controller.c=2:10 (got {text!r})")
    try:
        return name.strip(), (float(low), float(high))
    except ValueError:
        raise ValueError(f"--gain {text!r}: LOW and HIGH must be numbers") from None


def main(args) -> int:
    if not args.gains:
        raise ValueError("give at least one --gain NAME=LOW:HIGH, e.g. --gain controller.c=2:10")
    gains = dict(_parse_gain(g) for g in args.gains)
    uncertainty = None
    if args.uncertainty:
        from pathlib import Path

        from .scenario import _require_toml
        path = Path(args.uncertainty)
        if not path.is_file():
            raise ValueError(f"uncertainty file {args.uncertainty!r} does not exist")
        data = _require_toml().loads(path.read_text(encoding="utf-8"))
        uncertainty = data.get("uncertainty", data)
    res = tune(args.scenario, gains, uncertainty=uncertainty, objective=args.objective, n=args.n, seed=args.seed,
               maxiter=args.maxiter, popsize=args.popsize, overrides=args.overrides or None,
               num_threads=args.threads, log=args.log, resume=True if args.log else None,
               progress=not args.no_progress)
    print(res.summary())
    n_check = args.n if args.validate_n is None else args.validate_n
    if n_check:
        print(res.validate(n=n_check, seed=args.validate_seed).summary())
    if args.log:
        print(f"log: {args.log}")
    return 0


class _TuneModule(types.ModuleType):
    """hsuv.tune is this module and, called, the function tune() (importing the module sets the
    package's attribute to the module, so the module itself must be callable)."""

    def __call__(self, *args, **kwargs):
        return tune(*args, **kwargs)


sys.modules[__name__].__class__ = _TuneModule
