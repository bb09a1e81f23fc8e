"""The gain-scheduled LQR ("lqr"): its Riccati solution against SciPy's, its closed loop, the
schedule's interpolation, the shipped scenario through the exit in physical density, the lanes
engine against the scalar one, and refused settings."""
from __future__ import annotations

import numpy as np
import pytest

import hsuv
from hsuv import _core
from hsuv.montecarlo import run_batch

linalg = pytest.importorskip("scipy.linalg")


def lqr(model=None, **settings):
    return hsuv.controllers.make("lqr", model if model is not None else hsuv.Model(), **settings)


@pytest.mark.parametrize("a21, a22, b2, q_theta, q_omega, r", [
    (3.0, -0.5, -40.0, 400.0, 4.0, 1.0),
    (-2.0, -1.5, -40.0, 10.0, 0.0, 0.1),
    (0.8, 0.2, 2.5, 1.0, 1.0, 3.0),
    (1.2, -0.05, -0.05, 400.0, 4.0, 1.0),  # the air's authority
])
def test_riccati_solution_matches_scipy(a21, a22, b2, q_theta, q_omega, r):
    A = np.array([[0.0, 1.0], [a21, a22]])
    B = np.array([[0.0], [b2]])
    P = linalg.solve_continuous_are(A, B, np.diag([q_theta, q_omega]), np.array([[r]]))
    d = _core.solve_pitch_lqr(a21, a22, b2, q_theta, q_omega, r)
    assert np.allclose(d.P, P, rtol=1e-8, atol=1e-12 * np.abs(P).max())
    K = (B.T @ P / r).ravel()
    assert np.allclose(np.ravel(d.K), K, rtol=1e-8)
    poles = np.linalg.eigvals(A - B @ np.ravel(d.K)[None, :])
    assert np.all(poles.real < 0)
    # The law's stiffness and damping are the closed loop's s^2 + damping s + stiffness.
    assert np.allclose(np.poly(poles)[1:], [d.damping, d.stiffness], rtol=1e-9)


def test_design_points_follow_the_schedule():
    ctrl = lqr()
    design = ctrl.design
    assert [d.sigma for d in design] == [1.0, 0.5, 0.0]
    assert ctrl.controller_model.name == "scheduled"  # auto, in physical density
    # The fin loses its authority in air, and the design its bandwidth.
    assert abs(design[2].b2) < abs(design[0].b2) / 100
    assert design[2].stiffness < design[0].stiffness / 10
    for d in design:
        assert d.residual < 1e-9


def command(ctrl, model, x0, e1=0.0):
    x = np.array([20.0, 0.0, 0.0, 0.0, x0, 0.0])
    inp = _core.make_control_input(model, 0.0, x, 0.0, -e1, 0.0, 0.0, False)
    return inp, ctrl.evaluate(inp, np.zeros(0))[0].delta_cmd


def test_gains_interpolate_between_schedule_points():
    model = hsuv.Model()
    ctrl = lqr(model)
    d = ctrl.design
    L = model.vehicle.L
    for sigma, expect in [(1.0, d[0].stiffness), (0.5, d[1].stiffness), (0.0, d[2].stiffness),
                          (0.75, 0.5 * (d[0].stiffness + d[1].stiffness)),
                          (0.2, 0.4 * d[1].stiffness + 0.6 * d[2].stiffness)]:
        x0 = -(sigma - 0.5) * L
        inp, u0 = command(ctrl, model, x0)
        assert ctrl.scheduled_sigma(inp) == pytest.approx(sigma, abs=1e-12)
        _, u1 = command(ctrl, model, x0, e1=1e-3)
        g3 = ctrl.pitch_channel(inp)[1]
        assert -(u1 - u0) * g3 / 1e-3 == pytest.approx(expect, rel=1e-6, abs=1e-9)
    # A water controller model keeps the water gain in air.
    water = hsuv.controllers.make("lqr", model, "water")
    inp, _ = command(water, model, 0.4 * L)
    assert water.scheduled_sigma(inp) == 1.0


def test_scenario_tracks_through_the_exit_in_physical_density():
    sc = hsuv.load_scenario("lqr-exit-physical")
    res = sc.run()
    assert res.verdict == "tracked", res.verdict_reason
    m = res.metrics
    assert np.isfinite(m["exit_time"]) and m["time_saturated"] == 0.0
    # The perturbation (3.5 rad/s^2 of f3 and g3 in water) is not in the design: a bounded error.
    assert m["max_e1"] < np.radians(1.0)
    assert m["max_e1_after"] < np.radians(1.0)


def test_lanes_engine_equals_scalar_engine():
    c = hsuv.load_scenario("lqr-exit-physical").config
    names = ["controller.q_theta", "controller.r", "plant.mz_alpha"]
    v = np.array([[100.0, 1.0, 1.0], [400.0, 1.0, 0.9], [1600.0, 0.5, 1.1], [400.0, 2.0, 1.0], [50.0, 1.0, 0.95]])
    v[:, 2] *= c.get_parameter("plant.mz_alpha")
    s = run_batch(c, names, v, num_threads=2, engine="scalar")
    l = run_batch(c, names, v, num_threads=2, engine="lanes")
    assert s["engine"] == "scalar" and l["engine"] == "lanes"
    np.testing.assert_array_equal(s["status"], l["status"])
    np.testing.assert_array_equal(s["metrics"], l["metrics"])
    np.testing.assert_array_equal(s["final_state"], l["final_state"])


@pytest.mark.parametrize("settings", [
    {"r": 0.0}, {"r": -1.0}, {"q_theta": -1.0}, {"q_theta": 0.0}, {"q_omega": -0.5},
    {"schedule": (1.0, 0.5, -0.1)}, {"schedule": (1.5, 0.5, 0.0)}, {"schedule": (0.0, 0.5, 1.0)},
    {"schedule": (1.0, 0.5)}, {"design_speed": 0.0}, {"design_theta": np.pi / 2},
])
def test_bad_settings_are_refused(settings):
    with pytest.raises(ValueError) as exc:
        lqr(**settings)
    assert list(settings)[0] in str(exc.value)


def test_paper_density_needs_the_water_model():
    sc = hsuv.load_scenario("paper-fig2", ["controller.type=lqr", "controller.model=scheduled"])
    with pytest.raises(ValueError, match="paper density"):
        sc.run()


def test_closed_loop_linearisation_has_the_design_poles():
    # Nominal plant in water at the design point: the closed loop's Jacobian (exact, from the law
    # on AutoDiff) holds the poles of A - BK among its eigenvalues.
    sc = hsuv.load_scenario("paper-fig2-physical", ["controller.type=lqr"])
    lin = hsuv.linearize(sc, np.array([20.0, 0.0, 0.0, 0.0, -100.0, 0.0, 0.0, 0.0]))
    eig = np.linalg.eigvals(lin.A)
    d = hsuv.controllers.make("lqr", hsuv.Model()).design[0]
    A = np.array([[0.0, 1.0], [d.a21, d.a22]])
    B = np.array([[0.0], [d.b2]])
    for pole in np.linalg.eigvals(A - B @ np.ravel(d.K)[None, :]):
        assert np.min(np.abs(eig - pole)) < 1e-6 * abs(pole)
