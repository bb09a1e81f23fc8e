"""Bad input and faults end in a clear message or a truthful result, before work starts:
sweep chunks prove what they hold, outputs are checked before a run and written atomically,
sizes are bounded up front, and every public entry point names the field it refuses."""
import json
import math
import os
import stat
import subprocess
import sys
import time

import numpy as np
import pytest

import hsuv
from hsuv import _core, cli, sweep
from hsuv.montecarlo import montecarlo

pd = pytest.importorskip("pandas")

SHORT = {"simulation.t_end": 2.0}
SPREAD = {"parameters": {"plant.Cy_alpha": {"dist": "uniform", "rel": 0.2}}}
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


@pytest.fixture(scope="module")
def scen():
    return hsuv.load_scenario("paper-fig3", overrides=SHORT)


def run(scen, out, seed=7, messages=None, **kw):
    report = None if messages is None else messages.append
    return sweep.run_sweep(scen, out, n=6, seed=seed, uncertainty=SPREAD, chunk_size=2, progress=False,
                           report=report, **kw)


def same_table(a, b):
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        assert (x.tobytes() == y.tobytes()) if x.dtype.kind == "f" else list(x) == list(y), c


@pytest.fixture(scope="module")
def reference(scen, tmp_path_factory):
    return run(scen, tmp_path_factory.mktemp("ref"))


def chunk(out, k):
    return out / "chunks" / f"chunk_{k:06d}.npz"


# ------------------------------------------------------------------------------------------------
# Sweep chunks: fingerprint and checksum
def test_swapped_chunks_are_recomputed(scen, reference, tmp_path):
    run(scen, tmp_path)
    a, b = chunk(tmp_path, 0).read_bytes(), chunk(tmp_path, 1).read_bytes()
    chunk(tmp_path, 0).write_bytes(b)
    chunk(tmp_path, 1).write_bytes(a)
    messages = []
    r = run(scen, tmp_path, messages=messages)
    assert r.complete and sorted(k for k, _ in r.recomputed) == [0, 1]
    assert all("holds runs" in m for m in messages) and len(messages) == 2
    same_table(r.table, reference.table)


def test_chunk_of_another_seed_is_recomputed(scen, reference, tmp_path):
    other = tmp_path / "seed8"
    run(scen, other, seed=8)
    run(scen, tmp_path / "seed7")
    chunk(tmp_path / "seed7", 1).write_bytes(chunk(other, 1).read_bytes())
    messages = []
    r = run(scen, tmp_path / "seed7", messages=messages)
    assert [k for k, _ in r.recomputed] == [1] and "another sweep" in messages[0]
    same_table(r.table, reference.table)


def test_deleted_manifest_and_another_seed_recomputes_everything(scen, tmp_path):
    run(scen, tmp_path, seed=7)
    (tmp_path / sweep.MANIFEST).unlink()
    r = run(scen, tmp_path, seed=8, messages=[])
    assert len(r.recomputed) == 3
    same_table(r.table, montecarlo(scen, SPREAD, n=6, seed=8, progress=False, engine="scalar"))


def _rewrite(path, change):
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    change(d)
    np.savez(path, **d)


@pytest.mark.parametrize("edit", ["metrics", "missing_key", "shape", "rows", "columns", "status_type"])
def test_edited_or_malformed_chunk_is_recomputed(scen, reference, tmp_path, edit):
    run(scen, tmp_path)

    def change(d):
        if edit == "metrics":
            d["metrics"] = d["metrics"] * 1.5
        elif edit == "missing_key":
            del d["final_state"]
        elif edit == "shape":
            d["values"] = d["values"].reshape(1, -1)
        elif edit == "rows":
            d["metrics"] = d["metrics"][:1]
        elif edit == "columns":
            d["final_state"] = d["final_state"][:, :3]
        else:
            d["status"] = d["status"].astype(str)
        if edit != "metrics":  # a consistent checksum, so the structural check itself is tested
            d["checksum"] = np.array(sweep._checksum(d))

    _rewrite(chunk(tmp_path, 2), change)
    messages = []
    r = run(scen, tmp_path, messages=messages)
    assert [k for k, _ in r.recomputed] == [2] and len(messages) == 1
    assert str(chunk(tmp_path, 2)) in messages[0]
    same_table(r.table, reference.table)


def test_load_sweep_leaves_out_a_foreign_chunk(scen, tmp_path):
    run(scen, tmp_path)
    _rewrite(chunk(tmp_path, 0), lambda d: d.update(metrics=d["metrics"] + 1.0))
    r = sweep.load_sweep(tmp_path, report=None)
    assert not r.complete and len(r.table) == 4 and [k for k, _ in r.recomputed] == [0]


def test_truncated_manifest_names_the_file(scen, tmp_path):
    run(scen, tmp_path)
    m = tmp_path / sweep.MANIFEST
    m.write_text(m.read_text()[:40])
    with pytest.raises(ValueError, match=str(m)):
        run(scen, tmp_path)
    with pytest.raises(ValueError, match=str(m)):
        sweep.load_sweep(tmp_path)
    assert run(scen, tmp_path, force=True).complete  # --force starts over


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_sweep_files_honour_the_umask(scen, tmp_path, umask):
    old = os.umask(umask)
    try:
        run(scen, tmp_path)
    finally:
        os.umask(old)
    for p in [tmp_path / sweep.MANIFEST, chunk(tmp_path, 0)]:
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask, p


def test_run_out_is_atomic_when_the_write_fails(tmp_path, monkeypatch):
    res = hsuv.load_scenario("paper-fig3", overrides=SHORT).run()
    out = tmp_path / "log.csv"
    out.write_text("previous\n")

    def full_disk(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(hsuv._files.os, "fsync", full_disk)
    with pytest.raises(OSError):
        res.to_csv(out)
    assert out.read_text() == "previous\n" and sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]
    with pytest.raises(OSError):
        res.to_npz(tmp_path / "log.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


# ------------------------------------------------------------------------------------------------
# Sizes bounded before work starts
def test_montecarlo_huge_n_is_refused_at_once():
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"n = 1000000000000 runs would need about .* of memory"):
        montecarlo("paper-fig3", n=10**12, progress=False)
    assert time.perf_counter() - t0 < 5.0


def cli_run(args, timeout=60):
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "hsuv"] + args, capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr, time.perf_counter() - t0


@pytest.mark.parametrize("step, message", [("1e-9", "of memory"), ("0", "grid_step must be > 0.0"),
                                           ("-1", "grid_step must be > 0.0"), ("nan", "grid_step must not be NaN")])
def test_sweep_grid_step_is_checked(tmp_path, step, message):
    code, out, err, _ = cli_run(["sweep", "paper-fig3", "--n", "2", "--out", str(tmp_path / "s"), "--grid-step", step,
                                 "--no-progress"])
    assert code == 2 and message in err and "Traceback" not in err, err
    assert not (tmp_path / "s" / "chunks").exists()


@pytest.mark.parametrize("args, message", [(["--chunk-size", "0"], "chunk_size must be >= 1"),
                                           (["--threads", "99999999999"], "num_threads must be <= 4096"),
                                           (["--threads", "-1"], "num_threads must be >= 0")])
def test_sweep_sizes_are_checked(tmp_path, args, message):
    code, _, err, _ = cli_run(["sweep", "paper-fig3", "--n", "2", "--out", str(tmp_path / "s"), "--no-progress"] + args)
    assert code == 2 and message in err and "Traceback" not in err, err


# ------------------------------------------------------------------------------------------------
# Output paths and settings checked before the run
@pytest.mark.parametrize("flag, path, message", [
    ("--out", "{tmp}/missing/x.csv", "does not exist"),
    ("--out", "/proc/x.csv", "cannot be written"),
    ("--out", "{tmp}/x.txt", "must end in .csv, .npz or .parquet"),
    ("--out", "{tmp}", "is a directory"),
    ("--plot", "/proc/x.png", "cannot be written"),
    ("--plot", "{tmp}/missing/x.png", "does not exist"),
    ("--plot", "{tmp}/x.notaformat", "must end in one of"),
])
def test_run_output_paths_are_checked_before_the_run(tmp_path, flag, path, message):
    if flag == "--plot":
        pytest.importorskip("matplotlib")
    code, out, err, _ = cli_run(["run", "paper-fig3", flag, path.format(tmp=tmp_path)])
    assert code == 2 and message in err and "Traceback" not in err, err
    assert "status" not in out  # refused before the run, not after


@pytest.mark.skipif(IS_ROOT, reason="root may write into a read-only directory")
def test_run_read_only_output_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        code, _, err, _ = cli_run(["run", "paper-fig3", "--out", str(ro / "x.csv")])
        assert code == 2 and "cannot be written" in err
    finally:
        ro.chmod(0o755)


def test_sweep_output_paths_are_checked_before_the_run(tmp_path):
    pytest.importorskip("matplotlib")
    code, _, err, _ = cli_run(["sweep", "paper-fig3", "--n", "2", "--out", str(tmp_path / "s"), "--no-progress",
                               "--plot", "/proc/envelope.png"])
    assert code == 2 and "--plot" in err and "cannot be written" in err
    assert not (tmp_path / "s" / "chunks").exists()
    code, _, err, _ = cli_run(["sweep", "paper-fig3", "--n", "2", "--out", "/proc/sweep", "--no-progress"])
    assert code == 2 and "cannot be written" in err and "Traceback" not in err


@pytest.mark.parametrize("value", ["1e30", "inf", "nan", "1.5", "0", "true"])
def test_integer_settings_are_checked(value):
    code, _, err, _ = cli_run(["run", "paper-fig3", "--set", f"simulation.max_steps={value}"])
    assert code == 2 and "max_steps" in err and "Traceback" not in err, err


def test_unreachable_dask_scheduler_fails_fast(tmp_path):
    pytest.importorskip("dask.distributed")
    code, _, err, seconds = cli_run(["sweep", "paper-fig3", "--n", "2", "--out", str(tmp_path / "s"), "--no-progress",
                                     "--dask", "tcp://127.0.0.1:1"], timeout=60)
    assert code == 2 and "cannot connect to a Dask scheduler at 'tcp://127.0.0.1:1'" in err, err
    assert seconds < sweep.DASK_CONNECT_TIMEOUT + 15


# ------------------------------------------------------------------------------------------------
# One validation layer: TypeError / ValueError naming the field
def _bound_structs():
    return [_core.VehicleParams(), _core.Environment(), _core.Thrust(), _core.ModelOptions(), _core.ReferenceModel(),
            _core.Command(), _core.Perturbation(), _core.SlidingModeGains(), _core.FeedbackLinearizationGains(),
            _core.AdaptiveSettings(), _core.PidGains(), _core.SimulationOptions(), _core.ScenarioConfig(),
            _core.ScenarioConfig().controller, _core.ControlOutput(0.0)]


def _settable_fields(obj):
    cls = type(obj)
    return [n for n in dir(cls) if isinstance(getattr(cls, n, None), property) and getattr(cls, n).fset is not None]


def test_every_field_of_every_bound_struct_names_itself():
    checked = 0
    for obj in _bound_structs():
        cls = type(obj).__name__
        for name in _settable_fields(obj):
            before = getattr(obj, name)
            for bad in ("abc", None, object()):
                with pytest.raises(TypeError, match=rf"{cls}\.{name} must be .*got "):
                    setattr(obj, name, bad)
            if isinstance(before, (bool, float, int)) and not hasattr(before, "name"):
                with pytest.raises(TypeError, match=rf"{cls}\.{name}"):
                    setattr(obj, name, 1 if isinstance(before, bool) else True)
            setattr(obj, name, before)  # a value of the right type is taken
            checked += 1
    assert checked > 80


def test_vehicle_field_message():
    v = hsuv.VehicleParams()
    with pytest.raises(TypeError, match=r"VehicleParams\.m must be a number, got 'abc' \(str\)"):
        v.m = "abc"
    with pytest.raises(ValueError, match=r"Perturbation\.delta_k3 must have 5 entries, got 6"):
        _core.Perturbation().delta_k3 = [1.0] * 6
    with pytest.raises(ValueError, match=r"SimulationOptions\.max_steps must be an integer in"):
        _core.SimulationOptions().max_steps = 10**30
    with pytest.raises(TypeError, match=r"SimulationOptions\.max_steps must be an integer, got 1.5"):
        _core.SimulationOptions().max_steps = 1.5


@pytest.mark.parametrize("call, exc, field", [
    (lambda: hsuv.simulate(hsuv.Model(), ["a", 0, 0, 0, -20, 0], 0.1), TypeError, "initial_state"),
    (lambda: hsuv.simulate(hsuv.Model(), [20, 0, 0, 0, -20], 0.1), ValueError, "x0"),
    (lambda: hsuv.simulate(hsuv.Model(), [20, 0, 0, 0, -20, 0], "1"), TypeError, "t_end"),
    (lambda: hsuv.simulate(hsuv.Model(), [20, 0, 0, 0, -20, 0], 0.1, dt=True), TypeError, "dt"),
    (lambda: hsuv.simulate(hsuv.Model(), [20, 0, 0, 0, -20, 0], 0.1, max_steps=math.inf), ValueError, "max_steps"),
    (lambda: hsuv.controllers.adaptive_backstepping(hsuv.Model(), phi_reference=[1] * 6), ValueError,
     "phi_reference"),
    (lambda: hsuv.controllers.adaptive_backstepping(hsuv.Model(), phi_reference=[1.0]), ValueError, "phi_reference"),
    (lambda: hsuv.controllers.adaptive_backstepping(hsuv.Model(), backstep="no"), TypeError, "backstep"),
    (lambda: hsuv.controllers.sliding_mode(hsuv.Model(), k="8"), TypeError, "k"),
    (lambda: hsuv.controllers.pid(kp=math.nan), ValueError, "kp"),
    (lambda: hsuv.Model(yc_inertia="no"), TypeError, "yc_inertia"),
    (lambda: hsuv.Model(kappa="1"), TypeError, "kappa"),
    (lambda: hsuv.perturbation(phi_scale=[1, 2]), ValueError, "phi_scale"),
    (lambda: hsuv.perturbation(density_scaled=1), TypeError, "density_scaled"),
    (lambda: hsuv.command("sine", amplitude_deg="5"), TypeError, "amplitude_deg"),
    (lambda: montecarlo("paper-fig3", n=math.nan, progress=False), ValueError, "n"),
    (lambda: montecarlo("paper-fig3", n=math.inf, progress=False), ValueError, "n"),
    (lambda: montecarlo("paper-fig3", n=2.5, progress=False), ValueError, "n"),
    (lambda: montecarlo("paper-fig3", n=True, progress=False), TypeError, "n"),
    (lambda: montecarlo("paper-fig3", n=2, chunk_size=0, progress=False), ValueError, "chunk_size"),
    (lambda: montecarlo("paper-fig3", n=2, num_threads=10**11, progress=False), ValueError, "num_threads"),
    (lambda: montecarlo("paper-fig3", n=2, seed=-1, progress=False), ValueError, "seed"),
    (lambda: montecarlo("paper-fig3", {"controller.k": {"dist": "choice", "values": [True]}}, n=2, progress=False),
     TypeError, "values"),
    (lambda: hsuv.load_scenario("paper-fig3").run(dt="0.01"), TypeError, "dt"),
    (lambda: hsuv.Model().derivatives(0.0, ["a"] * 6, 0.0), TypeError, "x must be"),
    (lambda: hsuv.Model().f3_g3(0.0, [1.0] * 5), ValueError, "x must have 6 entries"),
    (lambda: hsuv.load_scenario("paper-fig3", overrides=["initial.v=nan"]), ValueError, "[initial] v"),
    (lambda: hsuv.load_scenario("paper-fig3", overrides={"simulation.integrator": []}), ValueError, "integrator"),
    (lambda: hsuv.load_scenario("paper-fig3", overrides={"controller.type": [1]}), ValueError, "type"),
])
def test_entry_points_name_the_field(call, exc, field):
    with pytest.raises(exc) as info:
        call()
    assert field in str(info.value)


def test_python_controller_num_states_is_checked():
    class Bad:
        num_states = 1.5

        def evaluate(self, inp, xc):
            return 0.0

    with pytest.raises(TypeError, match=r"controller\.num_states must be an integer, got 1\.5"):
        hsuv.simulate_closed_loop(hsuv.Model(), Bad(), [20, 0, 0, 0, -20, 0], 0.1)
