"""Benchmark of the Monte Carlo layer (reported in docs/montecarlo.md, not asserted in tests).

    python bench/bench_batch.py [--n 200] [--dask]

Runs per second for paper-fig3 (t_end 10 s, RK4 1 ms, ~10^4 steps per run):
  * the C++ batch (_core.run_batch) on 1 and 2 threads,
  * a Python ThreadPoolExecutor over single runs (make_simulator().run() releases the GIL),
  * a plain Python loop over single runs,
and (--dask) the Dask overhead per chunk on a LocalCluster of 2 workers: wall time of n
one-run tasks against two n/2-run tasks, per extra task.
"""
import argparse
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import hsuv
from hsuv import _core
from hsuv.montecarlo import MonteCarloPlan, montecarlo, run_batch


def single(cfg_base, names, row):
    cfg = _core.copy_config(cfg_base)
    for name, v in zip(names, row):
        cfg.set_parameter(name, float(v))
    r = _core.make_simulator(cfg).run(cfg.x0)
    return _core.compute_metrics(r, cfg.plant_vehicle.delta_max).values()


def best_of(fn, repeat=3):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dask", action="store_true")
    a = ap.parse_args()
    print(f"paper-fig3, n = {a.n}, {os.cpu_count()} cores, load average before: {os.getloadavg()[0]:.2f}")
    for t_end in (10.0, 1.0):  # the full run, and a short one where per-run overhead shows
        scen = hsuv.load_scenario("paper-fig3", overrides={"simulation.t_end": t_end})
        plan = MonteCarloPlan(scen, n=a.n, seed=0)
        cfg, names, values = plan.config, plan.names, plan.samples()
        rows = []
        for nt in (1, 2):
            t = best_of(lambda: run_batch(cfg, names, values, num_threads=nt), a.repeat)
            rows.append((f"C++ batch, {nt} thread{'s' if nt > 1 else ''}", t))
        with ThreadPoolExecutor(2) as pool:
            t = best_of(lambda: list(pool.map(lambda r: single(cfg, names, r), values)), a.repeat)
        rows.append(("Python ThreadPoolExecutor(2) over single runs", t))
        t = best_of(lambda: [single(cfg, names, r) for r in values], a.repeat)
        rows.append(("Python loop over single runs", t))
        t = best_of(lambda: montecarlo(scen, n=a.n, seed=0, progress=False), a.repeat)
        rows.append(("hsuv.montecarlo (sampling + batch + DataFrame, all cores)", t))
        base = rows[0][1]
        print(f"\nt_end = {t_end:g} s, {len(names)} uncertain parameters")
        print(f"{'method':58s} {'runs/s':>8s} {'vs 1 thread':>11s}")
        for name, t in rows:
            print(f"{name:58s} {a.n / t:8.1f} {base / t:11.2f}")

    if a.dask:
        from dask.distributed import Client, LocalCluster
        short = hsuv.load_scenario("paper-fig3", overrides={"simulation.t_end": 0.05})
        m = 100
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
                Client(cl) as client:
            montecarlo(short, n=4, client=client, chunk_size=2, progress=False)  # warm up the workers
            t_many = best_of(lambda: montecarlo(short, n=m, client=client, chunk_size=1, progress=False), a.repeat)
            t_two = best_of(lambda: montecarlo(short, n=m, client=client, chunk_size=m // 2, progress=False), a.repeat)
            t_fig3 = best_of(lambda: montecarlo("paper-fig3", n=a.n, client=client, chunk_size=max(1, a.n // 4),
                                                progress=False), 1)
        print(f"Dask LocalCluster(2): {m} one-run tasks {t_many:.3f} s, 2 tasks {t_two:.3f} s -> "
              f"{(t_many - t_two) / (m - 2) * 1e3:.2f} ms wall per extra task")
        print(f"Dask LocalCluster(2), paper-fig3, 4 chunks: {a.n / t_fig3:.1f} runs/s")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
