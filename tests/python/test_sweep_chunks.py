"""A resumed sweep recomputes a chunk file that is readable but does not fit (wrong number of
rows or columns in any of its arrays), and the final table is then the same as a direct Monte
Carlo run of the same samples."""
import numpy as np
import pytest

import hsuv
from hsuv import sweep
from hsuv.montecarlo import MonteCarloPlan, montecarlo, run_batch

pd = pytest.importorskip("pandas")

SHORT = {"simulation.t_end": 4.0}
SPREAD = {"parameters": {"plant.Cy_alpha": {"dist": "uniform", "rel": 0.2},
                         "plant.mz_alpha": {"dist": "uniform", "rel": 0.2}}}
N, CHUNK = 6, 3


@pytest.fixture(scope="module")
def scen():
    return hsuv.load_scenario("paper-fig3", overrides=SHORT)


@pytest.fixture(scope="module")
def reference(scen):
    """The table of the same runs computed without any sweep machinery."""
    return montecarlo(scen, SPREAD, n=N, seed=4, progress=False, engine="scalar")


def same_table(a, b):
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        assert (x.tobytes() == y.tobytes()) if x.dtype.kind == "f" else list(x) == list(y), c


def _drop_row(a):
    return a[:-1]


def _add_column(a):
    return np.concatenate([a, a[:, :1]], axis=1)


BAD = {
    "values_extra_column": lambda d: d.update(values=_add_column(d["values"])),
    "values_and_status_short": lambda d: d.update(values=_drop_row(d["values"]), status=_drop_row(d["status"])),
    "metrics_short": lambda d: d.update(metrics=_drop_row(d["metrics"])),
    "metrics_extra_column": lambda d: d.update(metrics=_add_column(d["metrics"]),
                                               metric_names=np.append(d["metric_names"], "foreign")),
    "metric_names_foreign": lambda d: d.update(metric_names=np.array(["x"] * len(d["metric_names"]))),
    "final_state_columns": lambda d: d.update(final_state=d["final_state"][:, :5]),
    "status_long": lambda d: d.update(status=np.append(d["status"], 0)),
    "trajectory_short": lambda d: d.update(traj_theta_error=_drop_row(d["traj_theta_error"])),
}


@pytest.mark.parametrize("how", sorted(BAD))
def test_a_chunk_that_does_not_fit_is_recomputed(scen, reference, tmp_path, how):
    first = sweep.run_sweep(scen, tmp_path, n=N, seed=4, uncertainty=SPREAD, chunk_size=CHUNK, progress=False)
    assert first.complete
    same_table(first.table, reference)
    good_traj = first.trajectories["theta_error"].copy()
    path = tmp_path / "chunks" / "chunk_000001.npz"
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    BAD[how](d)
    np.savez(path, **d)
    (tmp_path / "results.parquet").unlink(missing_ok=True)
    (tmp_path / "results.csv").unlink(missing_ok=True)

    again = sweep.run_sweep(scen, tmp_path, n=N, seed=4, uncertainty=SPREAD, chunk_size=CHUNK, progress=False)
    assert again.complete
    same_table(again.table, reference)
    np.testing.assert_array_equal(again.trajectories["theta_error"], good_traj)
    same_table(sweep.load_sweep(tmp_path).table, reference)
    with np.load(path) as z:  # rewritten with the right shapes
        assert z["values"].shape == (CHUNK, 2) and z["metrics"].shape[0] == CHUNK


def test_stored_trajectories_are_the_batch_grid_values(scen, tmp_path):
    """The envelopes a sweep stores (float32) against the C++ batch on the same grid, and the
    grid itself: 0, 0.1, ..., t_end inclusive."""
    r = sweep.run_sweep(scen, tmp_path, n=N, seed=4, uncertainty=SPREAD, chunk_size=CHUNK, progress=False)
    grid = np.arange(41) * 0.1  # t_end = 4.0
    np.testing.assert_allclose(r.grid, grid, rtol=0, atol=1e-12)
    plan = MonteCarloPlan(scen, SPREAD, N, 4)
    b = run_batch(scen.config, plan.names, plan.samples(), 1, r.grid, ["theta", "theta_c", "e1", "delta_e"],
                  engine="scalar")
    traj = np.asarray(b["trajectories"]).reshape(N, len(r.grid), 4)
    np.testing.assert_array_equal(r.trajectories["theta_error"], (traj[:, :, 0] - traj[:, :, 1]).astype(np.float32))
    np.testing.assert_array_equal(r.trajectories["e1"], traj[:, :, 2].astype(np.float32))
    np.testing.assert_array_equal(r.trajectories["delta_e"], traj[:, :, 3].astype(np.float32))


@pytest.mark.parametrize("how", sorted(BAD))
def test_a_resealed_chunk_that_does_not_fit_is_recomputed(scen, reference, tmp_path, how):
    """The same chunks, but re-sealed: checksum and samples hash recomputed over the edited
    arrays, as a buggy writer of the right sweep would leave them. Only the shape checks can
    tell (a chunk must hold the rows and columns of its run range), and the table stays right."""
    first = sweep.run_sweep(scen, tmp_path, n=N, seed=4, uncertainty=SPREAD, chunk_size=CHUNK, progress=False)
    path = tmp_path / "chunks" / "chunk_000001.npz"
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    BAD[how](d)
    d["samples_sha256"] = np.array(sweep._samples_hash(d["values"]))
    d["checksum"] = np.array(sweep._checksum(d))
    np.savez(path, **d)
    (tmp_path / "results.parquet").unlink(missing_ok=True)
    (tmp_path / "results.csv").unlink(missing_ok=True)
    # Reading the directory (which has no samples to compare with) leaves the chunk out.
    partial = sweep.load_sweep(tmp_path, report=None)
    assert not partial.complete and len(partial.table) == N - CHUNK
    again = sweep.run_sweep(scen, tmp_path, n=N, seed=4, uncertainty=SPREAD, chunk_size=CHUNK, progress=False)
    assert again.complete
    same_table(again.table, reference)
    np.testing.assert_array_equal(again.trajectories["theta_error"], first.trajectories["theta_error"])
