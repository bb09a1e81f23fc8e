"""The full-envelope (cross-flow) hydrodynamics (docs/model.md, Hydrodynamics over the whole
circle): the tail-first re-entry runs to its end under RK4 and DOPRI5, RK4 converges at order 4
on it, a run through alpha = +-pi agrees with an independent SciPy integration, the option is
plumbed through Model, scenario files and the field lists, and the linear model says when a run
leaves its range."""
from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hsuv
from hsuv import _core, presets
from hsuv.model import nominal_model
from hsuv.scenario import load_scenario

import reference_plant as ref

REENTRY_X0 = [25.0, 0.0, 0.0, 0.3, -20.0, 0.0]


def reentry_model(hydrodynamics):
    v = presets.torpedo_533()
    v.thrust = hsuv.Thrust.table([0.0, 1.0, 1.1], [29419.95, 29419.95, 0.0])
    return hsuv.Model(v, density="physical", hydrodynamics=hydrodynamics)


def final_state(tr):
    return np.array([tr.v[-1], tr.alpha[-1], tr.omega[-1], tr.theta[-1], tr.x0[-1], tr.y0[-1]])


@pytest.mark.parametrize("integrator", ["rk4", "dopri5", "dop853"])
def test_tail_first_reentry_runs_to_its_end(integrator):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the cross-flow model is inside its range at every attitude
        tr = hsuv.simulate(reentry_model("cross_flow"), REENTRY_X0, t_end=7.5, integrator=integrator)
    assert tr.t[-1] == 7.5 and tr.verdict == "completed", tr.verdict
    names = [e.name for e in tr.events]
    assert names[:3] == ["nose_reaches_surface", "cb_crosses_surface", "tail_leaves_surface"]
    assert "tail_reenters" in names  # it falls back tail first
    assert np.degrees(np.abs(tr.alpha)).max() > 120.0


def test_rk4_converges_at_order_four_on_the_reentry():
    m = reentry_model("cross_flow")
    reference = final_state(hsuv.simulate(m, REENTRY_X0, t_end=7.5, integrator="dop853", rtol=1e-13, atol=1e-13))
    errors = [np.abs(final_state(hsuv.simulate(m, REENTRY_X0, t_end=7.5, integrator="rk4", dt=dt)) - reference).max()
              for dt in (8e-3, 4e-3, 2e-3)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(12.0 < r < 20.0 for r in ratios), (errors, ratios)


def test_linear_model_flags_a_run_that_leaves_its_range():
    with pytest.warns(hsuv.RangeWarning, match="linear hydrodynamics outside their range"):
        hsuv.simulate(reentry_model("linear"), REENTRY_X0, t_end=7.5, integrator="rk4")


def test_run_through_alpha_pi_matches_scipy():
    # Deep water, nearly tail first, turning: alpha passes +-pi once. The reference writes the
    # forces in the angle (sin, cos of alpha), hsuv in the body velocities.
    m = hsuv.Model(presets.torpedo_533(), density="physical", hydrodynamics="cross_flow")
    x0 = [15.0, 3.1, 1.0, 0.2, -300.0, 0.0]
    grid = np.linspace(0.0, 4.0, 81)
    tr = hsuv.simulate(m, x0, t_end=4.0, integrator="dop853", rtol=1e-12, atol=1e-12, t_eval=grid)
    assert np.sum(np.abs(np.diff(tr.alpha)) > np.pi) == 1, "the run must pass alpha = +-pi"
    p = ref.params_from_object(m.vehicle)
    for k in ("Cdc", "Sp", "eta", "xp"):
        p[k] = float(getattr(m.vehicle, k))
    env = ref.env_from_object(m.environment)
    sol = solve_ivp(lambda t, X: ref.rhs_body(t, X, 0.0, p, env, phase=0, hydrodynamics="cross_flow"),
                    (0.0, 4.0), ref.paper_to_body(x0), method="DOP853", rtol=1e-12, atol=1e-12, t_eval=grid)
    body = np.column_stack([tr.v * np.cos(tr.alpha), -tr.v * np.sin(tr.alpha), tr.omega, tr.theta, tr.x0, tr.y0])
    np.testing.assert_allclose(body, sol.y.T, rtol=0, atol=1e-8)


def test_model_option_is_plumbed():
    m = hsuv.Model(hydrodynamics="cross_flow")
    assert m.hydrodynamics == "cross_flow" and hsuv.Model().hydrodynamics == "linear"
    assert "cross_flow" in repr(m)
    assert pickle.loads(pickle.dumps(m)).hydrodynamics == "cross_flow"
    assert m.copy_with(kappa=0.5).hydrodynamics == "cross_flow"
    with pytest.raises(ValueError, match="hydrodynamics"):
        hsuv.Model(hydrodynamics="potential")
    assert "hydrodynamics" in [f[0] for f in _core.ModelOptions.fields()]


def test_scenario_files_take_the_option(tmp_path):
    s = load_scenario("paper-fig3-physical", overrides=['model.hydrodynamics="cross_flow"', "simulation.t_end=1"])
    assert s.config.model.hydrodynamics == _core.Hydrodynamics.cross_flow
    assert nominal_model(s.config).hydrodynamics == "cross_flow"
    assert load_scenario("paper-fig3").config.model.hydrodynamics == _core.Hydrodynamics.linear
    with pytest.raises(ValueError, match="hydrodynamics"):
        load_scenario("paper-fig3", overrides=['model.hydrodynamics="quadratic"'])


@pytest.mark.parametrize("field, bad", [("Cdc", -0.1), ("Sp", -1.0), ("eta", float("nan")), ("xp", float("inf"))])
def test_cross_flow_fields_are_checked(field, bad):
    v = presets.torpedo_533()
    setattr(v, field, bad)
    with pytest.raises(ValueError, match=f"VehicleParams.{field}"):
        hsuv.Model(v, hydrodynamics="cross_flow")


def test_presets_carry_the_cross_flow_data():
    for make in (presets.torpedo_533, presets.nps_auv2, presets.remus100):
        v = make()
        assert 1.0 <= v.Cdc <= 1.3 and 0.5 < v.eta < 1.0
        assert v.Sp == pytest.approx(v.L * v.d)


def test_geometry_scaling_keeps_the_planform():
    v = presets.torpedo_533()
    v.set_length(8.0)
    v.set_diameter(0.6)
    assert v.Sp == pytest.approx(8.0 * 0.6)


@pytest.mark.parametrize("height", [-30.0, 0.5, 30.0])  # water, crossing, air
def test_linearize_is_exact_for_cross_flow(height):
    m = hsuv.Model(hydrodynamics="cross_flow", density="physical")
    x = np.array([20.0, 2.0, 0.3, 0.4, height, 0.0])  # far outside the linear range
    A = m.linearize(0.0, x, 0.05)[0]
    fd = np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-6 * max(1.0, abs(x[j]))
        fd[:, j] = (m.derivatives(0.0, x + e, 0.05) - m.derivatives(0.0, x - e, 0.05)) / (2 * e[j])
    assert np.abs(A - fd).max() <= 1e-8 * np.abs(fd).max()


def test_range_warning_comes_from_the_streamed_metric_without_a_log_and_from_montecarlo():
    # The flow from behind from the start: |alpha| = 120 deg under the linear hydrodynamics.
    scen = hsuv.load_scenario("paper-fig2", overrides=["initial.alpha_deg=120", "simulation.t_end=0.3"])
    from hsuv.scenario import run_config

    cfg = hsuv._core.copy_config(scen.config)
    o = cfg.options
    o.log = hsuv._core.LogMode.metrics_only  # no per-step log: the metric still streams
    cfg.options = o
    with pytest.warns(hsuv.RangeWarning, match="linear hydrodynamics outside their range"):
        res = run_config(cfg)
    with pytest.warns(hsuv.RangeWarning):
        logged = scen.run()
    assert len(res) <= 1 and res.metrics["max_alpha"] >= np.radians(120.0)
    assert res.metrics["max_alpha"] == np.abs(logged.alpha).max()  # the streamed metric is the log's max
    pytest.importorskip("pandas")
    with pytest.warns(hsuv.RangeWarning, match=r"in 8 of 8 runs"):
        df = hsuv.montecarlo(scen, {"x0.v": {"dist": "uniform", "low": 18.0, "high": 22.0}}, n=8, progress=False)
    assert (df["max_alpha"] > np.pi / 2).all()
    calm = hsuv.load_scenario("paper-fig2", overrides=["simulation.t_end=0.3"])
    with warnings.catch_warnings():
        warnings.simplefilter("error", hsuv.RangeWarning)  # inside the range: no warning
        hsuv.montecarlo(calm, {"x0.v": {"dist": "uniform", "low": 18.0, "high": 22.0}}, n=8, progress=False)
