"""The lanes engine of the batch (vectorised across runs) from Python: agreement with the scalar
engine, determinism across threads, the engine keyword of run_batch / montecarlo, errors."""
import numpy as np
import pytest

from hsuv import _core
from hsuv.montecarlo import run_batch


def _fig3(t_end=6.0):
    c = _core.ScenarioConfig()
    c.model.density = _core.DensityMode.paper
    c.perturbation.delta_f3 = 3.5
    c.perturbation.delta_g3 = 3.5
    c.options.t_end = t_end
    return c


NAMES = ["plant.Cy_alpha", "plant.mz_alpha", "plant.Cy_delta", "plant.mz_delta", "plant.lambda22"]


def _values(c, n, seed=1):
    rng = np.random.default_rng(seed)
    nominal = np.array([c.get_parameter(k) for k in NAMES])
    return nominal * (1.0 + rng.uniform(-0.2, 0.2, size=(n, len(NAMES))))


def test_lanes_agree_with_scalar():
    c = _fig3()
    v = _values(c, 24)
    s = run_batch(c, NAMES, v, num_threads=2, engine="scalar")
    l = run_batch(c, NAMES, v, num_threads=2, engine="lanes")
    assert s["engine"] == "scalar" and l["engine"] == "lanes"
    np.testing.assert_array_equal(s["status"], l["status"])
    np.testing.assert_allclose(l["metrics"], s["metrics"], rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(l["final_state"], s["final_state"], rtol=1e-12, atol=1e-12)


def test_auto_picks_lanes_without_grid_and_scalar_with_grid():
    c = _fig3(1.0)
    v = _values(c, 3)
    assert run_batch(c, NAMES, v)["engine"] == "lanes"  # the default is "auto"
    assert run_batch(c, NAMES, v, engine="scalar")["engine"] == "scalar"
    assert run_batch(c, NAMES, v, engine="auto")["engine"] == "lanes"
    assert run_batch(c, NAMES, v, grid=[0.0, 0.5, 1.0], engine="auto")["engine"] == "scalar"


def test_lanes_bit_identical_across_threads_and_chunks():
    c = _fig3()
    v = _values(c, 21, seed=4)
    a = run_batch(c, NAMES, v, num_threads=1, engine="lanes")
    b = run_batch(c, NAMES, v, num_threads=2, engine="lanes")
    p = run_batch(c, NAMES, v[9:], num_threads=1, engine="lanes")
    assert a["metrics"].tobytes() == b["metrics"].tobytes()
    assert a["final_state"].tobytes() == b["final_state"].tobytes()
    assert a["metrics"][9:].tobytes() == p["metrics"].tobytes()


def test_lanes_raises_for_non_vectorisable_scenarios():
    c = _fig3(0.5)
    c.options.control_period = 0.01
    with pytest.raises(ValueError, match="not vectorisable.*control_period"):
        run_batch(c, NAMES, _values(c, 2), engine="lanes")
    assert run_batch(c, NAMES, _values(c, 2), engine="auto")["engine"] == "scalar"
    with pytest.raises(ValueError, match="trajectories"):
        run_batch(_fig3(0.5), NAMES, _values(c, 2), grid=[0.0, 0.5], engine="lanes")
    with pytest.raises(ValueError, match="engine"):
        run_batch(_fig3(0.5), NAMES, _values(c, 2), engine="gpu")


def test_dopri5_batches_run_on_adaptive_lanes_equal_to_the_scalar_engine():
    c = _fig3(3.0)
    c.options.integrator = _core.IntegratorKind.dopri5
    c.options.rtol, c.options.atol = 1e-8, 1e-11
    v = _values(c, 19, seed=8)
    lanes = run_batch(c, NAMES, v, num_threads=2)
    scalar = run_batch(c, NAMES, v, num_threads=1, engine="scalar")
    assert lanes["engine"] == "lanes"
    assert lanes["metrics"].tobytes() == scalar["metrics"].tobytes()
    assert lanes["final_state"].tobytes() == scalar["final_state"].tobytes()
    assert list(lanes["status"]) == list(scalar["status"])


def test_dop853_batches_run_on_adaptive_lanes_equal_to_the_scalar_engine():
    c = _fig3(3.0)
    c.options.integrator = _core.IntegratorKind.dop853
    c.options.rtol, c.options.atol = 1e-10, 1e-12
    v = _values(c, 19, seed=9)
    lanes = run_batch(c, NAMES, v, num_threads=2, engine="auto")
    scalar = run_batch(c, NAMES, v, num_threads=1, engine="scalar")
    assert lanes["engine"] == "lanes"
    assert lanes["metrics"].tobytes() == scalar["metrics"].tobytes()
    assert lanes["final_state"].tobytes() == scalar["final_state"].tobytes()
    assert list(lanes["status"]) == list(scalar["status"])
    assert list(scalar["status"]) == [0] * len(v)
