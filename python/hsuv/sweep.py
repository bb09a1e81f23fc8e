"""Resumable Monte Carlo sweeps on disk: ``hsuv sweep SCENARIO --n 100000 --out DIR``.

DIR holds ``manifest.json`` (what the sweep is: scenario data, n, seed, chunk size, the
uncertainty, the grid; and which chunks are done) and ``chunks/chunk_NNNNNN.npz``, one per
finished chunk, each written to a temporary file and renamed (``os.replace``), so a chunk file
exists only when it is complete. Killed and restarted with the same arguments, a sweep skips the
finished chunks (the chunk files are the truth; the manifest's list is informative) and the final
table (``results.parquet``, or ``results.csv`` without pyarrow) is the same as an uninterrupted
run: run i depends only on (seed, i), never on which chunks ran when.

    hsuv sweep paper-fig3 --n 2000 --plot envelope.png
    hsuv sweep paper-fig3 --n 100000 --out runs/fig3 --dask tcp://scheduler:8786 --plots-dir runs/fig3/plots

Python: ``run_sweep(...)`` and ``load_sweep(DIR)``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from . import _core
from .uncertainty import SAMPLING
from .montecarlo import (DEFAULT_TRAJECTORY_COLUMNS, MonteCarloPlan, _progress, _require_pandas, _run_chunk_task,
                         auto_chunk_size, chunk_bounds, frame_of, run_batch)

__all__ = ["run_sweep", "load_sweep", "add_cli", "main", "SweepResult", "MANIFEST", "FORMAT"]

MANIFEST = "manifest.json"
FORMAT = "hsuv-sweep/1"
# What must match for a restart to resume (anything else, e.g. thread count, may change).
_IDENTITY = ("format", "scenario_data", "n", "seed", "chunk_size", "names", "uncertainty", "grid",
             "trajectory_columns")
# Stored per run on the grid (float32: for envelopes, not for the table).
_STORED_TRAJECTORIES = ("theta_error", "e1", "delta_e")


class SweepResult:
    """A finished (or partial) sweep: ``table`` (DataFrame), ``grid``, ``trajectories``
    {name: (n_done, n_grid) float32} with theta_error = theta - theta_c, e1, delta_e [rad],
    ``manifest`` and ``complete``."""

    def __init__(self, out, manifest, table, grid, trajectories, complete):
        self.out, self.manifest, self.table, self.grid = Path(out), manifest, table, grid
        self.trajectories, self.complete = trajectories, complete

    def __repr__(self):
        return f"SweepResult({str(self.out)!r}, runs={len(self.table)}/{self.manifest['n']}, complete={self.complete})"


# ------------------------------------------------------------------------------------------------
def _atomic_write_bytes(path: Path, write) -> None:
    """write(file) into a temporary file beside path, fsync, then rename over path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _write_manifest(out: Path, manifest: dict) -> None:
    text = json.dumps(manifest, indent=1, sort_keys=True, allow_nan=True).encode()
    _atomic_write_bytes(out / MANIFEST, lambda f: f.write(text))


def _jsonable(x):
    """Round-trip through JSON, so a new manifest compares equal to a loaded one."""
    return json.loads(json.dumps(x, allow_nan=True, default=_json_default))


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    raise TypeError(f"cannot store {o!r} in the manifest")


def _chunk_path(out: Path, k: int) -> Path:
    return out / "chunks" / f"chunk_{k:06d}.npz"


def _save_chunk(path: Path, values, result) -> None:
    traj = result["trajectories"]
    cols = list(result["trajectory_columns"])
    stored = {}
    if traj.size:
        col = {c: traj[:, :, cols.index(c)] for c in cols}
        stored["theta_error"] = (col["theta"] - col["theta_c"]).astype(np.float32)
        stored["e1"] = col["e1"].astype(np.float32)
        stored["delta_e"] = col["delta_e"].astype(np.float32)
    arrays = dict(values=values, metrics=result["metrics"], metric_names=np.array(result["metric_names"]),
                  final_state=result["final_state"], status=np.asarray(result["status"], dtype=np.int64),
                  messages=np.array(list(result["messages"]) or [], dtype=str),
                  verdict=np.array(list(result["verdict"]) or [], dtype=str),
                  verdict_reason=np.array(list(result["verdict_reason"]) or [], dtype=str),
                  **{f"traj_{k}": v for k, v in stored.items()})
    _atomic_write_bytes(path, lambda f: np.savez(f, **arrays))


def _load_chunk(path: Path, expected_rows: int, n_names: int):
    """The chunk's arrays, or None if the file is missing or unreadable (then it is re-run)."""
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except Exception:  # a truncated or foreign file: recompute the chunk
        return None
    if not _chunk_fits(d, expected_rows, n_names):
        return None
    if d.get("verdict") is None or len(d["verdict"]) != expected_rows:  # written before runs had verdicts
        return None
    return d


def _chunk_fits(d, rows: int, n_names: int) -> bool:
    """Every array of a chunk has the rows and columns this sweep expects (a chunk of another
    sweep, version or writer that is readable but does not fit is recomputed)."""
    names = _core.Metrics.names()
    shapes = {"values": (rows, n_names), "metrics": (rows, len(names)), "final_state": (rows, 6),
              "status": (rows,)}
    if any(k not in d or d[k].shape != shape for k, shape in shapes.items()):
        return False
    if "metric_names" not in d or d["metric_names"].tolist() != list(names):
        return False
    return all(v.ndim == 2 and v.shape[0] == rows for k, v in d.items() if k.startswith("traj_"))


def _result_of(d) -> dict:
    n = len(d["status"])
    msgs = d["messages"].tolist() if d["messages"].size == n else [""] * n
    reasons = d["verdict_reason"].tolist() if d["verdict_reason"].size == n else [""] * n
    return {"metric_names": d["metric_names"].tolist(), "metrics": d["metrics"], "final_state": d["final_state"],
            "status": d["status"], "messages": msgs, "verdict": d["verdict"].tolist(), "verdict_reason": reasons}


# ------------------------------------------------------------------------------------------------
def default_grid(config, step: float = 0.1) -> np.ndarray:
    """0, step, ..., t_end (the envelope grid)."""
    t_end = config.options.t_end
    k = int(np.floor(t_end / step + 1e-9))
    g = np.arange(k + 1) * step
    return g[g <= t_end]


def _plan_manifest(plan, scenario_data, chunk_size, grid, columns) -> dict:
    bounds = chunk_bounds(plan.n, chunk_size)
    return _jsonable({
        "format": FORMAT, "scenario": plan.label, "scenario_data": scenario_data, "n": plan.n,
        "seed": int(plan.seed), "chunk_size": int(chunk_size), "names": plan.names,
        "uncertainty": plan.uncertainty.to_dict(), "nominal": plan.nominal, "grid": list(map(float, grid)),
        "trajectory_columns": list(columns), "hsuv_version": _version(),
        "chunks": [{"index": k, "start": a, "stop": b, "file": _chunk_path(Path("."), k).as_posix()}
                   for k, (a, b) in enumerate(bounds)],
        "done": [],
    })


def _version():
    try:
        from . import __version__
        return __version__
    except ImportError:  # pragma: no cover
        return "unknown"


def run_sweep(scenario, out, n: int = 1000, seed: int = 0, uncertainty=None, overrides=None, chunk_size=None,
              num_threads=None, client=None, grid_step: float = 0.1, progress: bool = True, force: bool = False,
              max_chunks=None) -> SweepResult:
    """Runs (or resumes) a sweep into directory ``out`` and returns the SweepResult.

    Restarting with the same scenario, n, seed, chunk size and uncertainty resumes; different
    ones raise ValueError unless ``force`` (which discards the old chunks). ``max_chunks`` stops
    after that many new chunks (as if killed between two chunks; for tests); the result is
    then partial (``complete`` False) and nothing is lost. With ``client`` (dask.distributed) the
    chunks run as Dask tasks and are written as they arrive."""
    out = Path(out)
    plan = MonteCarloPlan(scenario, uncertainty, n, seed, overrides)
    if plan.source is None:
        raise ValueError("a sweep records its scenario in the manifest: pass a scenario name, path or Scenario, "
                         "not a raw _core.ScenarioConfig")
    grid = default_grid(plan.config, grid_step)
    columns = list(DEFAULT_TRAJECTORY_COLUMNS)
    manifest_path = out / MANIFEST
    old = None
    if manifest_path.is_file():
        old = json.loads(manifest_path.read_text())
    if chunk_size is None:  # a resumed sweep keeps its chunking
        if old is not None and old.get("n") == plan.n and old.get("seed") == plan.seed and "chunk_size" in old:
            chunk_size = int(old["chunk_size"])
        elif client is not None:
            chunk_size = auto_chunk_size(plan.config, plan.n, sum(client.nthreads().values()) or 1)
        else:
            chunk_size = max(64, 16 * _core.batch_thread_count(0 if num_threads is None else int(num_threads), 1 << 20))
    manifest = _plan_manifest(plan, plan.source.data, chunk_size, grid, columns)
    if old is not None:
        diff = [k for k in _IDENTITY if old.get(k) != manifest.get(k)]
        if diff and not force:
            raise ValueError(f"{out} holds a different sweep ({', '.join(diff)} differ): use another --out, "
                             "the same arguments to resume, or --force to start over")
        if diff and force:
            for p in (out / "chunks").glob("chunk_*.npz"):
                p.unlink()
        else:
            manifest["done"] = old.get("done", [])
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    for stale in (out / "chunks").glob("*.tmp"):  # a temporary file of a killed run
        stale.unlink()

    chunks = manifest["chunks"]
    loaded = {}
    for c in chunks:
        d = _load_chunk(_chunk_path(out, c["index"]), c["stop"] - c["start"], len(plan.names))
        if d is not None:
            loaded[c["index"]] = d
    manifest["done"] = sorted(loaded)
    _write_manifest(out, manifest)
    todo = [c for c in chunks if c["index"] not in loaded]
    if max_chunks is not None:
        todo = todo[: max(0, int(max_chunks))]

    bar = _progress(plan.n, progress, f"sweep {plan.label}")
    if bar is not None:
        bar.update(sum(c["stop"] - c["start"] for c in chunks if c["index"] in loaded))

    def finished(c, values, result):
        path = _chunk_path(out, c["index"])
        _save_chunk(path, values, result)
        loaded[c["index"]] = _load_chunk(path, c["stop"] - c["start"], len(plan.names))
        manifest["done"] = sorted(loaded)
        _write_manifest(out, manifest)
        if bar is not None:
            bar.update(c["stop"] - c["start"])

    try:
        if client is None:
            threads = 0 if num_threads is None else int(num_threads)
            for c in todo:
                values = plan.samples(c["start"], c["stop"])
                finished(c, values, run_batch(plan.config, plan.names, values, threads, grid, columns))
        elif todo:
            from dask.distributed import as_completed
            threads = 1 if num_threads is None else int(num_threads)
            source = client.scatter(plan.source, broadcast=True)
            futures = {}
            for c in todo:
                values = plan.samples(c["start"], c["stop"])
                f = client.submit(_run_chunk_task, source, plan.names, values, threads, grid.tolist(), columns,
                                  pure=False)
                futures[f] = (c, values)
            for f in as_completed(list(futures)):
                c, values = futures[f]
                finished(c, values, f.result())
    finally:
        if bar is not None:
            bar.close()

    result = _collect(out, manifest, loaded, plan.names)
    if result.complete:
        _write_table(out, result.table)
    return result


def _collect(out, manifest, loaded, names) -> SweepResult:
    pd = _require_pandas()
    frames, trajs = [], {k: [] for k in _STORED_TRAJECTORIES}
    for c in manifest["chunks"]:
        d = loaded.get(c["index"])
        if d is None:
            continue
        frames.append(frame_of(names, d["values"], _result_of(d), c["start"]))
        for k in _STORED_TRAJECTORIES:
            if f"traj_{k}" in d:
                trajs[k].append(d[f"traj_{k}"])
    if frames:
        table = pd.concat(frames, ignore_index=True)
    else:
        empty = {"metric_names": _core.Metrics.names(), "metrics": np.empty((0, len(_core.Metrics.names()))),
                 "final_state": np.empty((0, 6)), "status": np.empty(0, dtype=np.int64), "messages": [],
                 "verdict": [], "verdict_reason": []}
        table = frame_of(names, np.empty((0, len(names))), empty, 0)
    for key in ("scenario", "n", "seed", "uncertainty", "nominal"):
        table.attrs[key] = manifest[key]
    table.attrs["sampling"] = manifest["uncertainty"]["sampling"]
    grid = np.asarray(manifest["grid"])
    traj = {k: (np.concatenate(v, axis=0) if v else np.empty((0, grid.size), np.float32)) for k, v in trajs.items()}
    complete = len(loaded) == len(manifest["chunks"])
    return SweepResult(out, manifest, table, grid, traj, complete)


def _write_table(out: Path, table) -> Path:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        path = out / "results.csv"
        _atomic_write_bytes(path, lambda f: f.write(table.to_csv(index=False).encode()))
        return path
    path = out / "results.parquet"
    _atomic_write_bytes(path, lambda f: table.to_parquet(f, index=False))
    return path


def load_sweep(out) -> SweepResult:
    """A sweep directory as a SweepResult (finished chunks only; ``complete`` says if all are)."""
    out = Path(out)
    if not (out / MANIFEST).is_file():
        raise ValueError(f"{out} is not a sweep directory (no {MANIFEST})")
    manifest = json.loads((out / MANIFEST).read_text())
    loaded = {}
    for c in manifest["chunks"]:
        d = _load_chunk(_chunk_path(out, c["index"]), c["stop"] - c["start"], len(manifest["names"]))
        if d is not None:
            loaded[c["index"]] = d
    return _collect(out, manifest, loaded, manifest["names"])


# ------------------------------------------------------------------------------------------------
def add_cli(subparsers) -> argparse.ArgumentParser:
    """Adds the ``sweep`` subcommand to an argparse subparsers object; dispatch with main(args)."""
    s = subparsers.add_parser("sweep", help="Monte Carlo sweep over the scenario's uncertainty (resumable)",
                              description=__doc__.split("\n\n")[0])
    s.add_argument("scenario", help="shipped scenario name or path of a .toml file")
    s.add_argument("--n", type=int, default=1000, help="number of runs (default 1000)")
    s.add_argument("--seed", type=int, default=0, help="seed of the samples (default 0)")
    s.add_argument("--out", metavar="DIR", help="sweep directory (default sweep-<scenario>-n<N>-s<seed>); "
                   "rerun with the same arguments to resume")
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scenario setting (repeatable)")
    s.add_argument("--uncertainty", metavar="FILE",
                   help="TOML file with an [uncertainty] table (default: the scenario's own)")
    s.add_argument("--sampling", choices=SAMPLING, help="override the uncertainty's sampling")
    s.add_argument("--chunk-size", type=int, help="runs per chunk file / Dask task (default: 64 locally, ~5 s per task on Dask)")
    s.add_argument("--threads", type=int, help="C++ threads per batch call (default: all cores locally, 1 per Dask task)")
    s.add_argument("--dask", metavar="ADDRESS", help="dask scheduler address, or local:N for a LocalCluster of N workers")
    s.add_argument("--grid-step", type=float, default=0.1, help="trajectory grid step for envelopes [s] (default 0.1)")
    s.add_argument("--plot", metavar="FILE", help="write the envelopes of theta - theta_c and of the tracking error e1 (PNG, PDF, SVG ...)")
    s.add_argument("--plots-dir", metavar="DIR", help="write all plots (envelope, histograms, CDFs, success rate, sensitivity)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.add_argument("--force", action="store_true", help="discard a different sweep found in --out")
    s.set_defaults(func=main)
    return s


def _uncertainty_from_args(args):
    table = None
    if args.uncertainty:
        from .scenario import _require_toml
        path = Path(args.uncertainty)
        if not path.is_file():
            raise ValueError(f"uncertainty file {args.uncertainty!r} does not exist")
        data = _require_toml().loads(path.read_text(encoding="utf-8"))
        table = data.get("uncertainty", data)
    if args.sampling:
        if table is None:
            from .scenario import load_scenario
            table = load_scenario(args.scenario, overrides=args.overrides or None).uncertainty
        table = dict(table or {})
        table["sampling"] = args.sampling
        table.setdefault("parameters", {})
    return table


def _client_from_args(address):
    if not address:
        return None, None
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ValueError("--dask needs dask.distributed: pip install 'hsuv[dask]'") from None
    if address.startswith("local:"):
        cluster = LocalCluster(n_workers=int(address.split(":", 1)[1]), threads_per_worker=1, processes=True)
        return Client(cluster), cluster
    return Client(address), None


def _summary(result) -> str:
    from .montecarlo import verdict_counts

    t = result.table
    ok = t["status"] == 0
    lines = [verdict_counts(t),
             f"{len(t)} runs, {int(ok.sum())} reached t_end, {int((t['status'] < 0).sum())} failed"]
    deg = 180.0 / np.pi
    for name in ("rms_e1", "max_e1", "max_e1_after"):
        q = np.nanpercentile(t[name].to_numpy() * deg, [50, 95, 100]) if len(t) else [np.nan] * 3
        lines.append(f"  {name:14s} [deg] median {q[0]:.4g}  p95 {q[1]:.4g}  max {q[2]:.4g}")
    if len(t):
        q = np.nanpercentile(t["exit_speed"].to_numpy(), [5, 50, 95])
        lines.append(f"  exit_speed     [m/s] p5 {q[0]:.4g}  median {q[1]:.4g}  p95 {q[2]:.4g}")
    return "\n".join(lines)


def main(args) -> int:
    """Runs ``hsuv sweep`` from parsed arguments (see add_cli); returns the exit code."""
    from .scenario import load_scenario
    scenario = load_scenario(args.scenario, overrides=args.overrides or None)
    out = Path(args.out) if args.out else Path(f"sweep-{scenario.name}-n{args.n}-s{args.seed}")
    uncertainty = _uncertainty_from_args(args)
    client, cluster = _client_from_args(args.dask)
    try:
        result = run_sweep(scenario, out, n=args.n, seed=args.seed, uncertainty=uncertainty,
                           chunk_size=args.chunk_size, num_threads=args.threads, client=client,
                           grid_step=args.grid_step, progress=not args.no_progress, force=args.force)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    print(_summary(result))
    table = "results.parquet" if (out / "results.parquet").is_file() else "results.csv"
    print(f"wrote {out / table} and {out / MANIFEST}")
    if args.plot or args.plots_dir:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            print("hsuv: --plot needs matplotlib: pip install 'hsuv[plot]'. The sweep itself succeeded.",
                  file=sys.stderr)
            return 1
        from . import sweep_plots
        if args.plot:
            fig = sweep_plots.plot_envelopes(result, title=f"{result.manifest['scenario']}: {len(result.table)} runs")
            sweep_plots.save(fig, args.plot)
            print(f"wrote {args.plot}")
        if args.plots_dir:
            for path in sweep_plots.plot_sweep(result, args.plots_dir):
                print(f"wrote {path}")
    return 0


def _standalone(argv=None) -> int:
    """``python -m hsuv.sweep ...`` (the same as ``hsuv sweep ...``)."""
    parser = argparse.ArgumentParser(prog="hsuv")
    sub = parser.add_subparsers(dest="command", required=True)
    add_cli(sub)
    args = parser.parse_args(["sweep"] + list(sys.argv[1:] if argv is None else argv))
    try:
        return args.func(args)
    except ValueError as exc:
        print(f"hsuv: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(_standalone())
