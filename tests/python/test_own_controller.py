"""Monte Carlo and sweeps of one's own Python controller (hsuv.own_controller): a PID and a
feedback linearisation written in Python (own_controller_example.py) against the built-in C++
laws of the same gains on the same samples, determinism across worker counts and chunk sizes,
pickling of what crosses the process boundary, failing controllers, refused settings, and
``hsuv sweep --controller module:factory --workers N``."""
import functools
import json
import math
import os
import pathlib
import pickle
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import hsuv
from hsuv import _core
from hsuv.montecarlo import montecarlo

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the worker processes inherit sys.path
import own_controller_example as ex  # noqa: E402

pd = pytest.importorskip("pandas")
pytest.importorskip("scipy")

SPREAD = {"sampling": "random", "parameters": {
    "plant.Cy_alpha": {"dist": "uniform", "rel": 0.2},
    "plant.mz_alpha": {"dist": "uniform", "rel": 0.2},
    "vehicle.lambda22": {"dist": "uniform", "rel": 0.1},
    "x0.v": {"dist": "uniform", "low": 18.0, "high": 22.0},
}}


@pytest.fixture(scope="module")
def pid_scen():
    return hsuv.load_scenario("paper-fig3", overrides={"simulation.t_end": 2.0, "controller.type": "pid"})


def numeric(df):
    return [c for c in df.columns if df[c].dtype.kind == "f"]


def assert_tables_identical(a, b):
    assert list(a.columns) == list(b.columns)
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        if x.dtype.kind == "f":
            assert x.tobytes() == y.tobytes(), c
        else:
            assert list(x) == list(y), c


def assert_tables_close(a, b, rtol=1e-10, atol=1e-12):
    for c in numeric(a):
        np.testing.assert_allclose(b[c].to_numpy(), a[c].to_numpy(), rtol=rtol, atol=atol, equal_nan=True, err_msg=c)
    assert list(a.verdict) == list(b.verdict)
    assert list(a.status) == list(b.status)


# ------------------------------------------------------------------------------------------------
def test_python_pid_equals_the_builtin_pid_on_the_same_samples(pid_scen):
    builtin = montecarlo(pid_scen, SPREAD, n=8, seed=4, engine="scalar", progress=False)
    own = montecarlo(pid_scen, SPREAD, n=8, seed=4, controller=ex.make_pid, progress=False)
    for name in SPREAD["parameters"]:  # the same samples: a paired comparison
        assert own[name].to_numpy().tobytes() == builtin[name].to_numpy().tobytes()
    assert own[next(iter(SPREAD["parameters"]))].nunique() == 8
    assert_tables_close(builtin, own)
    assert (own.status == 0).all() and (own.max_e1 > 0).all()
    assert own.attrs["controller"].endswith("make_pid") and own.attrs["seed"] == 4


def test_python_pid_trajectories_equal_the_builtin_ones(pid_scen):
    grid = np.linspace(0.0, 2.0, 21)
    df_b, tr_b = montecarlo(pid_scen, SPREAD, n=3, seed=1, grid=grid, progress=False)
    df_o, tr_o = montecarlo(pid_scen, SPREAD, n=3, seed=1, grid=grid, controller=ex.make_pid, progress=False)
    assert tr_o.columns == tr_b.columns and tr_o.data.shape == tr_b.data.shape == (3, 21, 5)
    np.testing.assert_allclose(tr_o.data, tr_b.data, rtol=1e-10, atol=1e-12)
    assert np.isfinite(tr_o.data).all()


def test_python_feedback_linearization_equals_the_builtin_law_through_the_exit():
    # physical density: the law inverts the scheduled model, which Model.f3_g3 evaluates
    scen = hsuv.load_scenario("paper-fig3-physical", overrides={"simulation.t_end": 6.0,
                                                                "controller.type": "feedback_linearization"})
    builtin = montecarlo(scen, SPREAD, n=4, seed=2, engine="scalar", progress=False)
    own = montecarlo(scen, SPREAD, n=4, seed=2, controller=ex.make_feedback_linearization, progress=False)
    assert np.isfinite(builtin.exit_time).all()  # the runs cross the surface
    assert_tables_close(builtin, own)


def test_the_table_is_the_same_for_any_worker_count_and_chunk_size(pid_scen):
    one = montecarlo(pid_scen, SPREAD, n=6, seed=9, controller=ex.make_pid, num_workers=1, chunk_size=6,
                     progress=False)
    two = montecarlo(pid_scen, SPREAD, n=6, seed=9, controller=ex.make_pid, num_workers=2, chunk_size=1,
                     progress=False)
    spec = montecarlo(pid_scen, SPREAD, n=6, seed=9, controller="own_controller_example:make_pid", num_workers=2,
                      progress=False)
    assert_tables_identical(one, two)
    assert_tables_identical(one, spec)


def test_a_controller_object_starts_every_run_from_a_fresh_copy(pid_scen):
    law = ex.Counting()
    no_spread = {"parameters": {}}
    df = montecarlo(pid_scen, no_spread, n=3, seed=0, controller=law, progress=False)
    df2 = montecarlo(pid_scen, no_spread, n=3, seed=0, controller=law, num_workers=2, chunk_size=1, progress=False)
    assert law.calls == 0  # the caller's object is not the one that ran
    for c in numeric(df):  # identical runs: nothing a run did to its copy reached the next one
        assert np.unique(df[c].to_numpy()).size <= 1 or df[c].isna().all(), c
    assert_tables_identical(df, df2)


def test_a_cpp_law_object_runs_in_process_and_in_workers(pid_scen):
    g = pid_scen.config.controller.pid
    law = hsuv.controllers.pid(kp=g.kp, ki=g.ki, kd=g.kd, k_aw=g.k_aw, delta_max=g.delta_max)
    builtin = montecarlo(pid_scen, SPREAD, n=2, seed=3, engine="scalar", progress=False)
    assert_tables_identical(builtin, montecarlo(pid_scen, SPREAD, n=2, seed=3, controller=law, progress=False))
    assert_tables_identical(builtin, montecarlo(pid_scen, SPREAD, n=2, seed=3, controller=law, num_workers=2,
                                                progress=False))


def test_the_registry_laws_pickle_and_run_as_before():
    scen = hsuv.load_scenario("paper-fig3-physical", overrides={"simulation.t_end": 6.0})
    model = scen.nominal_model()
    laws = [_core.make_controller(scen.config), hsuv.controllers.sliding_mode(model, k=6.0, controller_model="air"),
            hsuv.controllers.feedback_linearization(model, kp=30.0), hsuv.controllers.pid(kp=3.0)]
    for law in laws:
        back = pickle.loads(pickle.dumps(law))
        assert type(back) is type(law) and back.settings == law.settings
        assert getattr(back, "controller_model", None) == getattr(law, "controller_model", None)
        assert scen.run(controller=back).data.tobytes() == scen.run(controller=law).data.tobytes()


# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("workers", [1, 2])
def test_a_controller_that_raises_fails_its_runs_only(pid_scen, workers):
    factory = functools.partial(ex.make_fails_after, 20.0)  # runs with x0.v > 20 m/s raise
    df = montecarlo(pid_scen, SPREAD, n=8, seed=5, controller=factory, num_workers=workers, chunk_size=3,
                    progress=False)
    bad = df["x0.v"] > 20.0
    assert 0 < bad.sum() < 8
    assert (df.status[bad] == _core.kBatchRunFailed).all() and (df.verdict[bad] == "failed").all()
    assert df.verdict_reason[bad].str.contains("ZeroDivisionError: the law divided by zero").all()
    assert df.message[bad].str.contains("fails_after|make_fails_after").all()
    assert df.max_e1[bad].isna().all()
    assert (df.status[~bad] == 0).all() and np.isfinite(df.max_e1[~bad]).all()


def test_a_controller_that_returns_nan_fails_its_runs_with_the_reason(pid_scen):
    df = montecarlo(pid_scen, SPREAD, n=3, seed=1, controller=ex.make_returns_nan, num_workers=2, progress=False)
    assert (df.verdict == "failed").all() and (df.status == _core.kBatchRunFailed).all()
    assert df.verdict_reason.str.contains("non-finite delta_cmd").all()


def test_settings_that_do_not_apply_are_refused(pid_scen):
    with pytest.raises(ValueError, match="num_threads"):
        montecarlo(pid_scen, n=2, controller=ex.make_pid, num_threads=2, progress=False)
    with pytest.raises(ValueError, match="engine"):
        montecarlo(pid_scen, n=2, controller=ex.make_pid, engine="lanes", progress=False)
    with pytest.raises(ValueError, match="num_workers"):
        montecarlo(pid_scen, n=2, num_workers=2, progress=False)
    with pytest.raises(ValueError, match="num_workers"):
        montecarlo(pid_scen, n=2, controller=ex.make_pid, num_workers=0, progress=False)
    with pytest.raises(TypeError, match="cannot be sent to worker processes"):
        montecarlo(pid_scen, n=2, controller=lambda cfg: ex.make_pid(cfg), num_workers=2, progress=False)
    with pytest.raises(ValueError, match="module:factory"):
        montecarlo(pid_scen, n=2, controller="make_pid", progress=False)
    with pytest.raises(ValueError, match="cannot import module 'no_such_module_here'"):
        montecarlo(pid_scen, n=2, controller="no_such_module_here:make", progress=False)
    with pytest.raises(ValueError, match="no attribute 'nope'"):
        montecarlo(pid_scen, n=2, controller="own_controller_example:nope", progress=False)
    with pytest.raises(TypeError, match="returned None"):
        montecarlo(pid_scen, n=2, controller=lambda cfg: None, progress=False)
    with pytest.raises(TypeError, match="controller must be"):
        montecarlo(pid_scen, n=2, controller=3.0, progress=False)
    with pytest.raises(ValueError, match="unknown trajectory column 'phihat_1'"):
        montecarlo(pid_scen, n=2, controller=ex.make_pid, grid=[0.0, 1.0], trajectory_columns=["phihat_1"],
                   progress=False)
    lambda_law = ex.Counting()
    lambda_law.hook = lambda: None  # deepcopy works, pickle does not
    with pytest.raises(TypeError, match="cannot be sent"):
        montecarlo(pid_scen, n=2, controller=lambda_law, num_workers=2, progress=False)


# ------------------------------------------------------------------------------------------------
def nan_equal(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def test_scenarios_configs_results_and_tables_pickle_and_round_trip_equal(pid_scen):
    scen = hsuv.load_scenario("paper-fig3", overrides={"simulation.t_end": 1.0})
    back = pickle.loads(pickle.dumps(scen))
    assert back.to_dict() == scen.to_dict() and back.config == scen.config and back.source == scen.source
    edited = hsuv.load_scenario("paper-fig3")
    edited.config.options.t_end = 0.75  # an in-place edit travels with the scenario
    assert pickle.loads(pickle.dumps(edited)).config.options.t_end == 0.75
    assert pickle.loads(pickle.dumps(scen.config)) == scen.config

    res = scen.run()
    r2 = pickle.loads(pickle.dumps(res))
    assert r2.data.tobytes() == res.data.tobytes() and r2.columns == res.columns
    assert set(r2.metrics) == set(res.metrics) and all(nan_equal(r2.metrics[k], res.metrics[k]) for k in res.metrics)
    assert (r2.verdict, r2.verdict_reason, r2.label, r2.status) == (res.verdict, res.verdict_reason, res.label, res.status)
    assert r2.config == res.config and r2.scenario.to_dict() == scen.to_dict()
    assert [(e.name, e.t) for e in r2.events] == [(e.name, e.t) for e in res.events]

    df, traj = montecarlo(pid_scen, SPREAD, n=3, seed=1, grid=[0.0, 1.0, 2.0], controller=ex.make_pid,
                          progress=False)
    d2, t2 = pickle.loads(pickle.dumps((df, traj)))
    assert_tables_identical(df, d2)
    assert d2.attrs == df.attrs
    assert t2.columns == traj.columns and t2.data.tobytes() == traj.data.tobytes()


def test_the_controller_sources_pickle():
    from hsuv.own_controller import ControllerSource

    for given in ("own_controller_example:make_pid", ex.make_pid, ex.Counting(), functools.partial(ex.make_fails_after, 1.0)):
        src = ControllerSource(given)
        back = pickle.loads(pickle.dumps(src))
        assert (back.kind, back.label) == (src.kind, src.label)


# ------------------------------------------------------------------------------------------------
def test_a_sweep_of_an_own_controller_records_it_and_does_not_resume_another(pid_scen, tmp_path):
    from hsuv.sweep import run_sweep

    out = tmp_path / "sw"
    a = run_sweep(pid_scen, out, n=4, seed=2, uncertainty=SPREAD, controller=ex.make_pid, num_workers=2,
                  grid_step=0.5, progress=False)
    assert a.complete and a.manifest["controller"]["name"] == "python_pid"
    builtin = run_sweep(pid_scen, tmp_path / "b", n=4, seed=2, uncertainty=SPREAD, grid_step=0.5, chunk_size=1,
                        progress=False)
    assert_tables_close(builtin.table, a.table)
    again = run_sweep(pid_scen, out, n=4, seed=2, uncertainty=SPREAD, controller=ex.make_pid, grid_step=0.5,
                      progress=False)  # resumed: nothing recomputed
    assert_tables_identical(a.table, again.table) and not again.recomputed
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep(pid_scen, out, n=4, seed=2, uncertainty=SPREAD, controller=ex.Counting(), grid_step=0.5,
                  progress=False)
    with pytest.raises(ValueError, match="different sweep"):  # nor the scenario's own law
        run_sweep(pid_scen, out, n=4, seed=2, uncertainty=SPREAD, grid_step=0.5, progress=False)


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(HERE)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def test_cli_sweep_with_a_module_factory_and_workers(tmp_path):
    base = ["sweep", "paper-fig3", "--set", "simulation.t_end=1.0", "--set", "controller.type=pid", "--n", "4",
            "--seed", "3", "--no-progress", "--grid-step", "0.5"]
    own = subprocess.run([sys.executable, "-m", "hsuv", *base, "--out", str(tmp_path / "own"), "--controller",
                          "own_controller_example:make_pid", "--workers", "2"], capture_output=True, text=True,
                         env=_env(), timeout=300)
    assert own.returncode == 0, own.stderr
    assert "controller python_pid (own_controller_example:make_pid)" in own.stdout
    manifest = json.loads((tmp_path / "own" / "manifest.json").read_text())
    assert manifest["controller"]["source"] == "own_controller_example:make_pid"
    ref = subprocess.run([sys.executable, "-m", "hsuv", *base, "--out", str(tmp_path / "ref")], capture_output=True,
                         text=True, env=_env(), timeout=300)
    assert ref.returncode == 0, ref.stderr
    from hsuv.sweep import load_sweep

    assert_tables_close(load_sweep(tmp_path / "ref").table, load_sweep(tmp_path / "own").table)
    script = pathlib.Path(sys.executable).with_name("hsuv")  # the console script: MODULE found in the current directory
    if script.is_file():
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)
        here = subprocess.run([str(script), *base, "--n", "2", "--out", str(tmp_path / "cwd"), "--controller",
                               "own_controller_example:make_pid", "--workers", "2"], capture_output=True, text=True,
                              env=env, cwd=str(HERE), timeout=300)
        assert here.returncode == 0, here.stderr
    bad = subprocess.run([sys.executable, "-m", "hsuv", *base, "--out", str(tmp_path / "x"), "--workers", "2"],
                         capture_output=True, text=True, env=_env(), timeout=120)
    assert bad.returncode == 2 and "--workers sets the worker processes of --controller" in bad.stderr
    bad = subprocess.run([sys.executable, "-m", "hsuv", *base, "--out", str(tmp_path / "y"), "--controller",
                          "own_controller_example:nope"], capture_output=True, text=True, env=_env(), timeout=120)
    assert bad.returncode == 2 and "no attribute 'nope'" in bad.stderr


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a process group")
def test_ctrl_c_stops_the_workers(tmp_path):
    cmd = [sys.executable, "-m", "hsuv", "sweep", "paper-fig3", "--n", "400", "--no-progress", "--out",
           str(tmp_path / "sw"), "--set", "controller.type=pid", "--controller", "own_controller_example:make_pid",
           "--workers", "2"]  # minutes of work
    # SIGINT back to its default in the child (a shell's background job inherits it ignored, and
    # Python then installs no KeyboardInterrupt handler)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(_children(proc.pid)) < 2:
            time.sleep(0.2)  # wait until the workers are started
        time.sleep(2.0)  # and at work
        children = _children(proc.pid)
        assert len(children) >= 2 and proc.poll() is None
        os.killpg(proc.pid, signal.SIGINT)  # what the terminal's Ctrl-C does
        t0 = time.monotonic()
        proc.wait(timeout=60)
        assert time.monotonic() - t0 < 30
        assert proc.returncode == 130
        assert "interrupted; the finished chunks stay in" in proc.stderr.read()
        time.sleep(0.5)
        assert not [p for p in children if pathlib.Path(f"/proc/{p}").exists() and _state(p) != "Z"]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _children(pid):
    out = []
    for p in pathlib.Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                fields = (p / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(p.name))
    return out


def _state(pid):
    try:
        return pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"
