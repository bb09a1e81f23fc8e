"""Resumable sweeps (hsuv sweep): resume after a simulated kill (between chunks, and a real
SIGKILL of the CLI) equals an uninterrupted run, atomic chunk files, manifest checks, plots."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import hsuv
from hsuv import sweep
from hsuv.montecarlo import montecarlo

pd = pytest.importorskip("pandas")

SHORT = {"simulation.t_end": 6.0}
SPREAD = {"parameters": {"plant.Cy_alpha": {"dist": "uniform", "rel": 0.2},
                         "plant.mz_alpha": {"dist": "uniform", "rel": 0.2}}}


@pytest.fixture(scope="module")
def scen():
    return hsuv.load_scenario("paper-fig3", overrides=SHORT)


def assert_same_table(a, b):
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        assert (x.tobytes() == y.tobytes()) if x.dtype.kind == "f" else list(x) == list(y), c


@pytest.fixture(scope="module")
def uninterrupted(scen, tmp_path_factory):
    out = tmp_path_factory.mktemp("full")
    return sweep.run_sweep(scen, out, n=10, seed=7, uncertainty=SPREAD, chunk_size=3, progress=False)


def test_uninterrupted_sweep_equals_montecarlo(scen, uninterrupted):
    assert uninterrupted.complete
    # A sweep stores trajectories, so it runs the scalar engine; montecarlo's default "auto" would
    # take the lanes kernel here (agreeing to ~1e-12, not bit for bit).
    df = montecarlo(scen, SPREAD, n=10, seed=7, progress=False, engine="scalar")
    assert_same_table(uninterrupted.table, df)
    assert (uninterrupted.out / "results.parquet").is_file() or (uninterrupted.out / "results.csv").is_file()
    m = json.loads((uninterrupted.out / sweep.MANIFEST).read_text())
    assert m["n"] == 10 and m["chunk_size"] == 3 and m["done"] == [0, 1, 2, 3]
    assert uninterrupted.trajectories["theta_error"].shape == (10, len(uninterrupted.grid))


def test_resume_after_simulated_kill_equals_uninterrupted(scen, uninterrupted, tmp_path):
    part = sweep.run_sweep(scen, tmp_path, n=10, seed=7, uncertainty=SPREAD, chunk_size=3, progress=False,
                           max_chunks=2)  # "killed" after two chunks
    assert not part.complete and len(part.table) == 6
    assert not (tmp_path / "results.parquet").exists()
    # What a kill in the middle of a write leaves behind: a temporary file, and (from a foreign
    # writer) a truncated chunk file. Neither may be taken as a finished chunk.
    (tmp_path / "chunks" / "chunk_000002.npz.abc.tmp").write_bytes(b"partial")
    (tmp_path / "chunks" / "chunk_000003.npz").write_bytes(b"PK\x03\x04truncated")
    done_before = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "chunks").glob("chunk_00000[01].npz")}
    full = sweep.run_sweep(scen, tmp_path, n=10, seed=7, uncertainty=SPREAD, progress=False)  # chunk size from the manifest
    assert full.complete
    assert_same_table(full.table, uninterrupted.table)
    np.testing.assert_array_equal(full.trajectories["theta_error"], uninterrupted.trajectories["theta_error"])
    assert not list((tmp_path / "chunks").glob("*.tmp"))
    # the finished chunks were skipped, not recomputed
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "chunks").glob("chunk_00000[01].npz")} == done_before
    assert_same_table(sweep.load_sweep(tmp_path).table, uninterrupted.table)


def test_resume_after_sigkill_of_the_cli(uninterrupted, tmp_path):
    unc = tmp_path / "unc.toml"
    unc.write_text('[uncertainty]\n[uncertainty.parameters]\n'
                   '"plant.Cy_alpha" = { dist = "uniform", rel = 0.2 }\n'
                   '"plant.mz_alpha" = { dist = "uniform", rel = 0.2 }\n')
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "hsuv.sweep", "paper-fig3", "--n", "10", "--seed", "7", "--chunk-size", "3",
           "--set", "simulation.t_end=6.0", "--uncertainty", str(unc), "--out", str(out), "--threads", "1",
           "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while time.time() < deadline and proc.poll() is None and not list((out / "chunks").glob("chunk_*.npz")):
        time.sleep(0.005)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    done = sorted(p.name for p in (out / "chunks").glob("chunk_*.npz"))
    assert done, proc.stderr.read().decode()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert_same_table(sweep.load_sweep(out).table, uninterrupted.table)
    assert_same_table(pd.read_parquet(out / "results.parquet") if (out / "results.parquet").is_file()
                      else pd.read_csv(out / "results.csv", keep_default_na=False), uninterrupted.table)


def test_different_sweep_in_the_same_directory_is_refused(scen, tmp_path):
    sweep.run_sweep(scen, tmp_path, n=4, seed=1, uncertainty=SPREAD, chunk_size=2, progress=False, max_chunks=1)
    with pytest.raises(ValueError, match="different sweep"):
        sweep.run_sweep(scen, tmp_path, n=4, seed=2, uncertainty=SPREAD, chunk_size=2, progress=False)
    with pytest.raises(ValueError, match="different sweep"):
        sweep.run_sweep(scen, tmp_path, n=4, seed=1, uncertainty=SPREAD, chunk_size=3, progress=False)
    r = sweep.run_sweep(scen, tmp_path, n=4, seed=2, uncertainty=SPREAD, chunk_size=2, progress=False, force=True)
    assert r.complete and r.table.attrs["seed"] == 2


def test_zero_spread_sweep_equals_nominal_run(scen, tmp_path):
    zero = {"parameters": {"plant.Cy_alpha": {"dist": "uniform", "rel": 0.0}}}
    r = sweep.run_sweep(scen, tmp_path, n=3, seed=0, uncertainty=zero, chunk_size=2, progress=False)
    cfg = scen.config
    m = hsuv._core.compute_metrics(hsuv._core.make_simulator(cfg).run(cfg.x0), cfg.plant_vehicle.delta_max).to_dict()
    for k, v in m.items():
        if k != "status":
            assert (r.table[k].to_numpy() == v).all(), k


def test_cli_with_plots(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "s"
    code = sweep._standalone(["paper-fig3", "--n", "6", "--set", "simulation.t_end=6.0", "--out", str(out),
                              "--plot", str(tmp_path / "envelope.png"), "--plots-dir", str(tmp_path / "plots"),
                              "--no-progress", "--sampling", "lhs"])
    assert code == 0
    assert (tmp_path / "envelope.png").stat().st_size > 1000
    for name in ("envelope.png", "envelope_e1.png", "histograms.png", "cdfs.png", "success_rate.png", "sensitivity.png"):
        assert (tmp_path / "plots" / name).is_file(), name
    assert "6 runs" in capsys.readouterr().out
    assert sweep._standalone(["paper-fig3", "--n", "2", "--out", str(out), "--no-progress"]) == 2  # different sweep


def test_add_cli_wires_into_a_parser():
    import argparse
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="command")
    sweep.add_cli(sub)
    args = p.parse_args(["sweep", "paper-fig3", "--n", "5", "--seed", "2"])
    assert args.func is sweep.main and args.n == 5 and args.seed == 2 and args.scenario == "paper-fig3"


def test_hsuv_cli_sweep_subcommand(tmp_path):
    from hsuv import cli
    out = tmp_path / "c"
    assert cli.main(["sweep", "paper-fig3", "--n", "3", "--set", "simulation.t_end=6.0", "--out", str(out),
                     "--no-progress"]) == 0
    assert len(sweep.load_sweep(out).table) == 3
    assert cli.main(["sweep", "paper-fig3", "--n", "-2", "--out", str(tmp_path / "d"), "--no-progress"]) == 2
