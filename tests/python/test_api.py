"""The Python API: keyword construction of the bound structs, reprs, the renamed arguments and
columns (with their deprecated old names), clear errors for unknown events and metrics, and
hsuv.montecarlo as both a module and a function."""
import importlib
import math
import warnings

import numpy as np
import pytest

import hsuv
from hsuv import _core
from hsuv.params import STRUCTS, struct_fields

X0 = [30.0, 0.0, 0.0, 0.2, -3.0, 0.0]


@pytest.fixture(scope="module")
def model():
    return hsuv.Model(hsuv.presets.vehicle("torpedo_533"), hsuv.presets.environment("torpedo_533"))


@pytest.fixture(scope="module")
def run():
    return hsuv.load_scenario("paper-fig3", overrides=["simulation.t_end=1"]).run()


# --- keyword construction ---------------------------------------------------------------------------
def test_vehicle_params_by_keyword():
    v = hsuv.VehicleParams(m=1234.5, Cy_alpha=3.0)
    base = hsuv.VehicleParams()
    assert v.m == 1234.5 and v.Cy_alpha == 3.0
    assert all(getattr(v, f) == getattr(base, f) for f in struct_fields(_core.VehicleParams) if f not in ("m", "Cy_alpha", "thrust"))
    with pytest.raises(TypeError, match="fields are m, L"):
        hsuv.VehicleParams(mass=1.0)
    with pytest.raises(ValueError):  # validated like any setting
        hsuv.VehicleParams(m=-1.0)


@pytest.mark.parametrize("cls", STRUCTS, ids=lambda c: c.__name__)
def test_every_struct_takes_its_fields_as_keywords(cls):
    default = cls()
    numeric = [f for f in struct_fields(cls) if type(getattr(default, f)) is float and math.isfinite(getattr(default, f))]
    if not numeric:
        pytest.skip("no finite float field")
    f = numeric[0]
    value = getattr(default, f) * 1.5 + 0.25
    obj = cls(**{f: value})
    assert getattr(obj, f) == value
    assert all(getattr(obj, g) == getattr(default, g) for g in numeric[1:])


def test_binding_keyword_constructors_still_validate():
    assert hsuv.Environment(rho_water=1000.0).rho_water == 1000.0
    with pytest.raises(ValueError):
        hsuv.Environment(rho_water=-1.0)
    assert _core.ReferenceModel(k1=2.0, k2=0.5).k1 == 2.0


# --- reprs ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("cls", STRUCTS, ids=lambda c: c.__name__)
def test_struct_reprs_show_fields(cls):
    text = repr(cls())
    assert "object at 0x" not in text and text.startswith(cls.__name__ + "(")
    assert len(text) < 1500


def test_config_and_controller_reprs(model):
    cfg = hsuv.load_scenario("paper-fig3").config
    text = repr(cfg)
    assert "adaptive_backstepping" in text and "t_end=" in text and "dopri5" not in text or "rk4" in text
    assert repr(cfg.controller).startswith("ControllerConfig(kind=adaptive_backstepping")
    assert "gamma=" in repr(cfg.controller) and "pid=" not in repr(cfg.controller)
    smc = hsuv.controllers.sliding_mode(model, k=4.0)
    assert "k=4" in repr(smc) and "SlidingModeController(" in repr(smc)
    ada = hsuv.controllers.adaptive_backstepping(model)
    assert "phihat_0" in repr(ada) and "object at" not in repr(ada)


def test_trajectories_repr_is_a_summary():
    tr = hsuv.montecarlo.Trajectories(np.linspace(0, 10, 10001), ("theta", "v"), np.zeros((3, 10001, 2)))
    text = repr(tr)
    assert "3 runs x 10001 times" in text and len(text) < 200
    assert "<pre>" in tr._repr_html_()


def test_jupyter_reprs(run, model):
    html = run._repr_html_()
    assert "<table" in html and run.verdict in html and "theta [rad]" in html
    traj = hsuv.simulate(model, X0, 0.2)
    assert "<table" in traj._repr_html_()
    md = run.scenario._repr_markdown_()
    assert "paper-fig3" in md and "```toml" in md
    assert "RunResult('paper-fig3'" in repr(run) and "verdict=" in repr(run)


def test_dir_lists_columns(run):
    assert {"theta", "e1", "lyapunov", "phihat_0"} <= set(dir(run))


# --- elevator callables -----------------------------------------------------------------------------
def test_elevator_callable_of_t_or_t_x(model):
    one = hsuv.simulate(model, X0, 0.5, elevator=lambda t: 0.01 * t)
    two = hsuv.simulate(model, X0, 0.5, elevator=lambda t, x: 0.01 * t)
    assert np.array_equal(one.data, two.data) and np.max(np.abs(one.delta_e)) > 0
    ufunc = hsuv.simulate(model, X0, 0.1, elevator=np.sin)
    assert np.allclose(ufunc.delta_e, np.sin(ufunc.t), atol=1e-15)
    with pytest.raises(TypeError, match=r"\(t\) or \(t, x\)"):
        hsuv.simulate(model, X0, 0.1, elevator=lambda t, x, y: 0.0)


# --- renamed arguments and columns ------------------------------------------------------------------
def test_initial_state_argument_and_the_old_x0(model):
    new = hsuv.simulate(model, initial_state=X0, t_end=0.2)
    with pytest.warns(DeprecationWarning, match="initial_state"):
        old = hsuv.simulate(model, x0=X0, t_end=0.2)
    assert np.array_equal(new.data, old.data)
    ctrl = hsuv.controllers.sliding_mode(model)
    a = hsuv.simulate_closed_loop(model, ctrl, initial_state=X0, t_end=0.2)
    with pytest.warns(DeprecationWarning):
        b = hsuv.simulate_closed_loop(model, ctrl, x0=X0, t_end=0.2)
    assert np.array_equal(a.data, b.data, equal_nan=True)
    with pytest.raises(TypeError, match="not both"):
        hsuv.simulate(model, X0, 0.2, x0=X0)
    with pytest.raises(TypeError, match="initial state"):
        hsuv.simulate(model, t_end=0.2)


def test_command_and_perturbation_keywords(model):
    ctrl = hsuv.controllers.sliding_mode(model)
    cmd = hsuv.command("step", amplitude_deg=3.0)
    pert = hsuv.perturbation(delta_f3=0.5)
    new = hsuv.simulate_closed_loop(model, ctrl, X0, 0.3, command=cmd, perturbation=pert)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = hsuv.simulate_closed_loop(model, ctrl, X0, 0.3, command_=cmd, perturbation_=pert)
    assert sorted(str(w.message) for w in caught if w.category is DeprecationWarning) == [
        "the argument command_= is now command=", "the argument perturbation_= is now perturbation="]
    assert np.array_equal(new.data, old.data, equal_nan=True)
    default = hsuv.simulate_closed_loop(model, ctrl, X0, 0.3)
    assert not np.array_equal(new.theta_c, default.theta_c)


def test_lyapunov_column_and_the_old_V(run):
    assert "lyapunov" in run.columns and "V" not in run.columns
    with pytest.warns(DeprecationWarning, match="lyapunov"):
        old = run.V
    assert np.array_equal(old, run.lyapunov)
    with pytest.warns(DeprecationWarning):
        assert np.array_equal(run["V"], run["lyapunov"])
    assert hsuv.VehicleParams().V > 0  # the volume keeps its name


# --- clear errors -----------------------------------------------------------------------------------
def test_event_names(run):
    assert run.event("cb_crosses_surface") is None or run.event("cb_crosses_surface").t > 0
    assert run.event("tail_reenters") is None  # a valid name that did not occur
    with pytest.raises(KeyError, match="cb_crosses_surface"):
        run.event("cb_cross")


def test_metric_typo_lists_the_metrics(run):
    with pytest.raises(KeyError, match="max_e1_after"):
        run.metrics["max_e1_afterr"]
    with pytest.raises(KeyError, match="max_e1_deg"):
        run.metrics_deg()["max_e1"]
    assert run.metrics["max_e1"] >= 0


def test_unknown_attribute_names_the_object(run):
    with pytest.raises(AttributeError, match="thetta"):
        run.thetta


# --- montecarlo: module and function ------------------------------------------------------------------
def test_montecarlo_is_a_module_and_callable():
    mc = importlib.import_module("hsuv.montecarlo")
    import hsuv.montecarlo as mc2

    assert mc is mc2 is hsuv.montecarlo
    assert callable(mc.run_batch) and callable(mc.success_rate) and callable(mc.montecarlo)
    pytest.importorskip("pandas")
    df = hsuv.montecarlo("paper-fig3", n=3, seed=1, progress=False, overrides=["simulation.t_end=0.5"])
    df2 = mc.montecarlo("paper-fig3", n=3, seed=1, progress=False, overrides=["simulation.t_end=0.5"])
    assert df.equals(df2) and len(df) == 3


# --- plot_run: open loop and the axes it is given ------------------------------------------------------
def test_plot_run_open_loop_and_one_axis(model, run, tmp_path):
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    from hsuv import plotting

    traj = hsuv.simulate(model, X0, 0.5, elevator=0.01)
    fig = plotting.plot_run(traj)
    assert len(fig.axes) == 9
    theta_ax = fig.axes[0]
    assert any(np.array_equal(line.get_ydata(), np.degrees(traj.theta)) for line in theta_ax.lines)
    plt.close(fig)
    fig, ax = plt.subplots()
    out = plotting.plot_run(run, ax=ax)
    assert out is fig and len(fig.axes) == 9
    plt.close(fig)
    fig = plt.figure()
    assert len(plotting.plot_run(hsuv.load_run(_written(run, tmp_path)), ax=fig).axes) == 9
    plt.close(fig)
    with pytest.raises(ValueError, match="9 axes"):
        plotting.plot_run(run, ax=[ax, ax])


def _written(run, tmp_path):
    path = tmp_path / "run.npz"
    run.write(path)
    return path


def test_core_views_print_their_fields(run):
    raw = run._result
    assert repr(raw).startswith(f"SimulationResult({len(run)} rows x {len(run.columns)} columns, status=success")
    v = hsuv.metrics.verdict(run)
    assert repr(v) == f"Verdict(name={v.name!r}, reason={v.reason!r})"
    assert repr(_core.ControlOutput(0.1, 0.2, 0.3)) == "ControlOutput(delta_cmd=0.1, s=0.2, lyapunov=0.3)"
    m = _core.compute_metrics(raw, 0.3)
    assert "max_e1=" in repr(m) and "object at" not in repr(m)
    assert "ElevatorSchedule(name=" in repr(_core.ElevatorSchedule.constant(0.1))
