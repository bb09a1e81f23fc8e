"""Run files (CSV, NPZ, parquet) carry units, version, scenario and verdict and read back bit for
bit; pickling of results, scenarios and configs; xarray views of runs and Monte Carlo results."""
import json
import math
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

import hsuv
from hsuv import _core

FORMATS = (".csv", ".npz", ".parquet")


@pytest.fixture(scope="module")
def run():
    return hsuv.load_scenario("paper-fig3", overrides=["simulation.t_end=2"]).run()


@pytest.fixture(scope="module")
def open_loop():
    model = hsuv.Model(hsuv.presets.vehicle("torpedo_533"), hsuv.presets.environment("torpedo_533"))
    return hsuv.simulate(model, [30.0, 0.0, 0.0, 0.2, -3.0, 0.0], 0.5, elevator=0.01, integrator="dopri5")


def _bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def _same_values(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])) for k in a)


def _same_run(back, res):
    assert back.columns == res.columns
    assert np.array_equal(_bits(back.data), _bits(res.data))  # bit for bit, NaN columns included
    assert back.metadata() == res.metadata()
    assert (back.verdict, back.verdict_reason, back.success) == (res.verdict, res.verdict_reason, res.success)
    assert [e.name for e in back.events] == [e.name for e in res.events]
    for a, b in zip(back.events, res.events):
        assert a.t == b.t and a.direction == b.direction and np.array_equal(a.state, np.asarray(b.state))
    assert back.units == res.units


@pytest.mark.parametrize("suffix", FORMATS)
def test_scenario_run_round_trips_bit_for_bit(run, tmp_path, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    path = tmp_path / f"run{suffix}"
    run.write(path)
    back = hsuv.load_run(path)
    _same_run(back, run)
    assert _same_values(back.metrics, run.metrics)
    assert back.hsuv_version == hsuv.__version__
    assert back.label == run.label and back.controller_name == run.controller_name
    assert back.undefined_columns == run.undefined_columns
    # the stored resolved scenario builds the config the run ran
    assert back.scenario.config == run.config
    assert back.scenario.name == run.scenario.name


@pytest.mark.parametrize("suffix", FORMATS)
def test_open_loop_trajectory_round_trips(open_loop, tmp_path, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    path = tmp_path / f"open{suffix}"
    getattr(open_loop, f"to_{suffix[1:]}")(path)
    back = hsuv.load_run(path)
    _same_run(back, open_loop)
    assert back.scenario is None and back.verdict == open_loop.verdict
    assert back.n_steps == open_loop.n_steps and back.status == open_loop.status
    assert back["regime"].dtype == np.int64 and np.array_equal(back.regime, open_loop.regime)


def test_csv_writes_the_shortest_exact_text(run, tmp_path):
    path = tmp_path / "run.csv"
    run.to_csv(path)
    lines = path.read_text().splitlines()
    body = [line for line in lines if not line.startswith("#")]
    assert body[0].split(",") == run.columns
    t_col = [row.split(",")[0] for row in body[1:]]
    assert t_col[3] == "0.003" and "0.0030000000000000001" not in path.read_text()
    values = np.array([[float(x) for x in row.split(",")] for row in body[1:]])
    assert np.array_equal(_bits(values), _bits(run.data))
    for row in body[1:40]:  # no token longer than the %.17g text, every one exact
        for tok, x in zip(row.split(","), [float(v) for v in row.split(",")]):
            assert len(tok) <= len(f"{x:.17g}") + 2 and float(tok) == x or math.isnan(x)
    meta = {line[2:].split(":", 1)[0]: line.split(":", 1)[1].strip() for line in lines if line.startswith("# ")}
    assert lines[0] == f"# verdict: {run.verdict}"
    assert json.loads(meta["units"])[:4] == ["s", "m/s", "rad", "rad/s"]
    assert meta["hsuv_version"] == hsuv.__version__ and meta["scenario"] == "paper-fig3"
    assert "[controller]" in json.loads(meta["scenario_toml"])
    # pandas and numpy read it as before (the comment lines are skipped)
    pd = pytest.importorskip("pandas")
    df = pd.read_csv(path, comment="#")
    assert list(df.columns) == run.columns and np.array_equal(df["theta"].to_numpy(), run.theta)


def test_units_of_the_columns(run):
    u = run.units
    assert (u["t"], u["v"], u["theta"], u["omega"], u["delta_e"], u["x0"], u["sigma"]) == \
        ("s", "m/s", "rad", "rad/s", "rad", "m", "1")
    assert set(u) == set(run.columns)


def test_parquet_carries_unit_field_metadata(run, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    run.to_parquet(tmp_path / "r.parquet")
    schema = pq.read_schema(tmp_path / "r.parquet")
    assert schema.field("v").metadata[b"unit"] == b"m/s"
    assert json.loads(schema.metadata[b"hsuv"])["verdict"] == run.verdict


def test_parquet_without_pyarrow_names_the_extra(monkeypatch, run, tmp_path):
    import builtins

    real = builtins.__import__

    def no_pyarrow(name, *a, **k):
        if name.startswith("pyarrow"):
            raise ImportError("no pyarrow")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    with pytest.raises(ImportError, match=r"hsuv\[sweep\]"):
        run.write(tmp_path / "x.parquet")
    assert not (tmp_path / "x.parquet").exists()


def test_bad_suffixes_are_refused(run, tmp_path):
    with pytest.raises(ValueError, match=r"\.csv, \.npz or \.parquet"):
        run.write(tmp_path / "x.txt")
    with pytest.raises(ValueError, match="to_csv"):
        run.to_csv(tmp_path / "x.npz")
    with pytest.raises(ValueError, match="load_run reads"):
        hsuv.load_run(tmp_path / "x.txt")


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hsuv", *args], cwd=cwd, capture_output=True, text=True,
                          env={**os.environ, "MPLBACKEND": "Agg"})


def test_cli_out_parquet_and_early_suffix_check(tmp_path):
    pytest.importorskip("pyarrow")
    p = _cli("run", "paper-fig2", "--out", "fig2.parquet", "--set", "simulation.t_end=1", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    back = hsuv.load_run(tmp_path / "fig2.parquet")
    assert back.scenario.name == "paper-fig2" and back.verdict in p.stdout
    # a bad suffix is refused before the run: no verdict printed
    p = _cli("run", "paper-fig2", "--out", "fig2.txt", cwd=tmp_path)
    assert p.returncode == 2 and "verdict" not in p.stdout and ".parquet" in p.stderr


# --- pickling --------------------------------------------------------------------------------------
def test_run_result_pickles(run):
    back = pickle.loads(pickle.dumps(run))
    assert type(back) is hsuv.RunResult
    _same_run(back, run)
    assert _same_values(back.metrics, run.metrics) and back.config == run.config and back.label == run.label
    assert back.scenario.to_dict() == run.scenario.to_dict()
    assert np.array_equal(back.theta, run.theta)


def test_scenario_and_configs_pickle():
    scen = hsuv.load_scenario("paper-fig3", overrides=["controller.k=4"])
    back = pickle.loads(pickle.dumps(scen))
    assert back.to_dict() == scen.to_dict() and back.source == scen.source and back.name == scen.name
    cfg = scen.config
    cfg.plant_vehicle.Cy_alpha *= 1.1
    cfg.x0 = [40.0, 0.01, 0.0, 0.1, -5.0, 0.0]
    cfg2 = pickle.loads(pickle.dumps(cfg))
    assert cfg2 == cfg and cfg2.plant_vehicle.Cy_alpha == cfg.plant_vehicle.Cy_alpha
    assert np.array_equal(cfg2.x0, cfg.x0)
    # the same runs: the unpickled config simulates bit for bit like the original
    a = hsuv.scenario.run_config(cfg)
    b = hsuv.scenario.run_config(cfg2)
    assert np.array_equal(_bits(a.data), _bits(b.data))
    cfg2.controller.sliding_mode.k = 99.0
    assert cfg2 != cfg


@pytest.mark.parametrize("cls", hsuv.params.STRUCTS, ids=lambda c: c.__name__)
def test_every_bound_struct_pickles(cls):
    obj = cls()
    back = pickle.loads(pickle.dumps(obj))
    assert type(back) is cls and back == obj


def test_python_functions_refuse_to_pickle():
    with pytest.raises(TypeError, match="Python function"):
        pickle.dumps(hsuv.command("function", function=lambda t: 0.0))
    with pytest.raises(TypeError, match="Python function"):
        pickle.dumps(hsuv.perturbation(moment=lambda t: 1.0))


# --- xarray ----------------------------------------------------------------------------------------
def test_import_hsuv_does_not_import_xarray():
    code = "import sys, hsuv; print('xarray' in sys.modules, 'pyarrow' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]


def test_run_to_xarray(run):
    pytest.importorskip("xarray")
    ds = run.to_xarray()
    assert np.array_equal(ds["t"].values, run.t) and ds["t"].attrs["units"] == "s"
    assert ds["theta"].attrs["units"] == "rad" and ds["v"].attrs["units"] == "m/s"
    assert np.array_equal(ds["e1"].values, run.e1, equal_nan=True)
    assert ds.attrs["verdict"] == run.verdict and ds.attrs["scenario"] == "paper-fig3"


def test_montecarlo_to_xarray():
    pytest.importorskip("xarray")
    pytest.importorskip("pandas")
    grid = np.linspace(0.0, 1.0, 11)
    df, traj = hsuv.montecarlo("paper-fig3", n=6, seed=3, grid=grid, progress=False,
                               overrides=["simulation.t_end=1"])
    da = traj.to_xarray(df)
    assert da.dims == ("run", "t", "column") and da.shape == (6, 11, len(traj.columns))
    assert np.array_equal(da.sel(column="theta").values, traj.column("theta"), equal_nan=True)
    assert da.attrs["units"]["v"] == "m/s" and np.array_equal(da["t"].values, grid)
    assert list(da["verdict"].values) == list(df["verdict"])
    with pytest.raises(ValueError, match="rows"):
        traj.to_xarray(df.iloc[:3])


def test_a_raw_config_ships_to_dask_workers():
    from hsuv.montecarlo import _ConfigSource

    cfg = hsuv.load_scenario("paper-fig3").config
    cfg.controller.sliding_mode.k = 5.5
    assert pickle.loads(pickle.dumps(_ConfigSource(cfg))).config() == cfg
