"""The verdict of a run: single runs, written files, the CLI (--check), Monte Carlo rows and sweep
tables, plot titles. Every verdict is checked against an independent judgement computed here
with numpy from the logged columns (the documented bounds of docs/scenarios.md)."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import hsuv
from hsuv import _core
from hsuv.montecarlo import montecarlo, reproduce_run, success_rate
from hsuv.scenario import load_scenario, run_config

ENV = {**os.environ, "MPLBACKEND": "Agg"}
EXIT_VERDICT = 3  # documented in docs/scenarios.md and the hsuv.cli docstring


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hsuv", *args], capture_output=True, text=True, cwd=cwd, env=ENV)


def numpy_verdict(res) -> str:
    """The documented judgement, from the log's columns (not from the C++ metrics)."""
    b = res.config.verdict
    t = res.t
    cols = [c for c in res.columns if c not in res.undefined_columns]
    if not res.ok:
        return "not reached"
    if not all(np.isfinite(res[c]).all() for c in cols) or not np.isfinite(np.abs(res.e1) ** 2).all():
        return "diverged"
    window = min(b.settle_after, t[-1])
    closed = res.closed_loop
    if closed and np.abs(res.theta - res.theta_c).max() > b.max_theta_error:
        return "tumbled"
    if np.abs(res.omega).max() > b.max_omega:
        return "tumbled"
    if not closed:
        return "completed"
    # the elevator value of a row is held over the interval after it
    at_limit = np.abs(res.delta_e[:-1]) >= (1 - 1e-9) * res.delta_max
    if np.sum(np.diff(t)[at_limit]) > b.max_time_saturated:
        return "saturated"
    if np.abs(res.e1[t >= window]).max() > b.max_e1_settled:
        return "lost_tracking"
    return "tracked"


# ------------------------------------------------------------------------------------------------
# single runs
@pytest.mark.parametrize("name, overrides", [
    ("paper-fig2", []), ("paper-fig3", []), ("paper-phi2", []), ("paper-fig2-physical", []),
    ("paper-fig3-physical", []), ("exit-water-model", []),
    ("paper-fig3", ["controller.type=smc"]), ("paper-fig3-physical", ["controller.type=smc"]),
    ("paper-fig2", ["controller.type=feedback_linearization"]), ("paper-fig2", ["controller.type=pid"]),
    ("paper-fig2", ["controller.type=open_loop", "controller.elevator_deg=2"]),
    ("paper-fig2", ["controller.type=open_loop", "controller.elevator_deg=-20"]),
])
def test_verdict_agrees_with_the_logged_columns(name, overrides):
    res = load_scenario(name, overrides).run()
    assert res.verdict == numpy_verdict(res), res.verdict_reason
    assert res.success == (res.verdict in ("tracked", "completed"))
    assert res.verdict_reason


def test_the_papers_scenarios_track_and_the_water_model_in_air_tumbles():
    for name in ("paper-fig2", "paper-fig3", "paper-phi2", "paper-fig2-physical", "paper-fig3-physical"):
        assert load_scenario(name).run().verdict == "tracked", name
    res = load_scenario("exit-water-model").run()
    assert res.ok  # the integrator reached t_end ...
    assert res.verdict == "tumbled" and not res.success  # ... but the vehicle did not survive
    assert math.degrees(np.abs(res.theta - res.theta_c).max()) > 100.0


def test_saturated_remus100_is_not_a_success():
    # remus100 5 m below the surface in physical density with the water model: the elevator sits
    # at its limit most of the 3 s and the vehicle turns over.
    res = load_scenario("paper-fig2", ["vehicle.preset=remus100", "model.density=physical", "controller.model=water",
                                       "initial.x0=-5", "simulation.t_end=3"]).run()
    at_limit = np.abs(res.delta_e[:-1]) >= (1 - 1e-9) * res.delta_max
    assert np.sum(np.diff(res.t)[at_limit]) > 2.0
    assert not res.success and res.verdict in ("tumbled", "saturated")
    assert res.verdict == numpy_verdict(res)


def test_overflowing_state_is_never_a_success():
    res = load_scenario("paper-fig2", ["initial.theta_deg=1e308", "simulation.t_end=0.5"]).run()
    assert math.isinf(res.metrics["rms_e1"])
    assert res.verdict == "diverged" and not res.success
    assert "rms_e1" in res.verdict_reason


class NanDiagnostics:
    """A law that claims a sliding variable and a Lyapunov function but returns NaN for both."""

    def evaluate(self, inp, xc):
        return _core.ControlOutput(-4.0 * (inp.x[3] - inp.z1r), math.nan, math.nan)


class Proportional:
    """A law without a sliding variable (returns a float)."""

    def evaluate(self, inp, xc):
        return -4.0 * (inp.x[3] - inp.z1r) - 1.0 * (inp.x[2] - inp.z2r)


def test_python_controller_with_nan_diagnostics_is_not_a_success():
    res = load_scenario("paper-fig2", ["simulation.t_end=1"]).run(controller=NanDiagnostics())
    assert res.ok and np.isnan(res.s).all() and np.isnan(res.lyapunov).all()
    assert res.undefined_columns == []  # it gave s and V: they must be finite
    assert res.verdict == "diverged" and not res.success
    assert res.metrics["non_finite"] == 2 * len(res)


def test_laws_without_a_sliding_variable_log_it_as_not_defined():
    res = load_scenario("paper-fig2", ["simulation.t_end=2"]).run(controller=Proportional())
    assert res.undefined_columns == ["s", "lyapunov"] and np.isnan(res.s).all() and np.isnan(res.lyapunov).all()
    assert res.metrics["non_finite"] == 0 and res.verdict == numpy_verdict(res)
    fl = load_scenario("paper-fig2", ["controller.type=feedback_linearization"]).run()
    assert fl.undefined_columns == ["s"] and np.isnan(fl.s).all() and np.isfinite(fl.lyapunov).all()
    assert fl.verdict == "tracked"
    pid = load_scenario("paper-fig2", ["controller.type=pid"]).run()
    assert pid.undefined_columns == ["s", "lyapunov"] and np.isnan(pid.s).all()
    smc = load_scenario("paper-fig2", ["controller.type=smc"]).run()
    assert smc.undefined_columns == [] and np.isfinite(smc.s).all()


def test_python_controller_runs_carry_its_own_name():
    res = load_scenario("paper-fig2", ["simulation.t_end=1"]).run(controller=Proportional())
    assert res.controller_name == "Proportional" and res.label == "Proportional"
    plt = pytest.importorskip("matplotlib.pyplot")
    from hsuv import plotting
    fig = plotting.plot_run(res)
    title = fig._suptitle.get_text()
    plt.close(fig)
    assert "adaptive_backstepping" not in title and "Proportional" in title
    assert title.splitlines()[0] == f"{res.verdict.upper()}: {res.verdict_reason}"  # upper case: no success


def test_plot_titles_lead_with_the_verdict():
    plt = pytest.importorskip("matplotlib.pyplot")
    from hsuv import plotting
    res = load_scenario("exit-water-model").run()
    fig = plotting.plot_run(res)
    assert fig._suptitle.get_text().startswith("TUMBLED: ")
    plt.close(fig)
    runs = hsuv.scenario.compare_controllers("paper-fig3", ["adaptive_backstepping", "smc"])
    fig = plotting.plot_comparison(runs)
    first = fig._suptitle.get_text().splitlines()[0]
    plt.close(fig)
    assert first == "adaptive_backstepping: tracked; smc: LOST_TRACKING"


# ------------------------------------------------------------------------------------------------
# the [verdict] table
def test_verdict_table_sets_the_bounds_and_round_trips():
    scen = load_scenario("paper-fig3", ["verdict.max_e1_settled_deg=0.1", "verdict.settle_after=7",
                                        "verdict.max_omega=0.15"])
    b = scen.config.verdict
    assert b.max_e1_settled == pytest.approx(math.radians(0.1)) and b.settle_after == 7 and b.max_omega == 0.15
    back = hsuv.Scenario.from_toml(scen.to_toml())
    assert back.to_dict()["verdict"] == scen.to_dict()["verdict"]
    res = scen.run()
    assert res.verdict == "tumbled" and "omega" in res.verdict_reason  # max |omega| ~0.19 rad/s
    assert res.verdict == numpy_verdict(res)
    defaults = _core.VerdictBounds()
    assert load_scenario("paper-fig2").to_dict()["verdict"] == {
        "settle_after": defaults.settle_after, "max_e1_settled_deg": math.degrees(defaults.max_e1_settled),
        "max_time_saturated": defaults.max_time_saturated,
        "max_theta_error_deg": math.degrees(defaults.max_theta_error), "max_omega": defaults.max_omega}


@pytest.mark.parametrize("override, words", [
    ("verdict.max_omega=-1", ["max_omega", "-1"]), ("verdict.settle_after=nan", ["settle_after"]),
    ("verdict.bogus=1", ["bogus"]),
])
def test_bad_verdict_bounds_are_refused(override, words):
    with pytest.raises(ValueError) as exc:
        load_scenario("paper-fig2", [override])
    assert all(w in str(exc.value) for w in words), str(exc.value)


# ------------------------------------------------------------------------------------------------
# written files
def test_written_files_carry_the_verdict(tmp_path):
    res = load_scenario("exit-water-model").run()
    res.to_csv(tmp_path / "run.csv")
    lines = (tmp_path / "run.csv").read_text().splitlines()
    assert lines[0] == f"# verdict: {res.verdict}" and lines[1] == f"# verdict_reason: {res.verdict_reason}"
    data = np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=sum(1 for x in lines if x.startswith("#")) + 1)
    assert data.shape == (len(res), len(res.columns))
    res.to_npz(tmp_path / "run.npz")
    z = np.load(tmp_path / "run.npz")
    assert str(z["verdict"]) == res.verdict == "tumbled" and str(z["verdict_reason"]) == res.verdict_reason


# ------------------------------------------------------------------------------------------------
# the CLI
def test_cli_prints_the_verdict_first_and_check_sets_the_exit_code(tmp_path):
    bad = cli("run", "exit-water-model")
    assert bad.returncode == 0, bad.stderr  # without --check the run itself succeeded
    assert "TUMBLED" in bad.stdout.splitlines()[0] and bad.stdout.splitlines()[1].split()[0] == "verdict"
    assert "status ok" not in bad.stdout
    bad = cli("run", "exit-water-model", "--check")
    assert bad.returncode == EXIT_VERDICT and "tumbled" in bad.stderr
    good = cli("run", "paper-fig2", "--check")
    assert good.returncode == 0, good.stdout + good.stderr
    assert good.stdout.splitlines()[1].split()[:2] == ["verdict", "tracked:"]
    cmp = cli("run", "paper-fig3", "--compare", "--controllers", "adaptive_backstepping,smc", "--check")
    assert cmp.returncode == EXIT_VERDICT and "smc: lost_tracking" in cmp.stderr
    overflow = cli("run", "paper-fig2", "--set", "initial.theta_deg=1e308", "--set", "simulation.t_end=0.5", "--check")
    assert overflow.returncode == EXIT_VERDICT and "DIVERGED" in overflow.stdout


# ------------------------------------------------------------------------------------------------
# Monte Carlo and sweeps
def _independent_count(name, n, seed, overrides=None):
    """Runs of the sweep re-run alone (scalar path), counted with numpy: max |e1| after the
    settling window within the bound."""
    count = 0
    for i in range(n):
        res = run_config(reproduce_run(name, i, n=n, seed=seed, overrides=overrides))
        b = res.config.verdict
        ok = res.ok and np.abs(res.e1[res.t >= b.settle_after]).max() <= b.max_e1_settled
        count += bool(ok)
    return count


@pytest.mark.parametrize("overrides", [None, ["verdict.max_e1_settled_deg=0.03"]])
def test_montecarlo_success_rate_counts_runs_within_the_tracking_bound(overrides):
    # paper-fig3-physical with its own 20 % spread of the plant's coefficients: every run tracks
    # within the default bound; a tight bound splits the runs, and the count still matches.
    n, seed = 24, 3
    df = montecarlo("paper-fig3-physical", n=n, seed=seed, progress=False, overrides=overrides)
    assert list(df.columns[:3]) == ["run", "verdict", "verdict_reason"]
    count = _independent_count("paper-fig3-physical", n, seed, overrides)
    assert success_rate(df) == count / n
    assert (df.verdict == "tracked").sum() == count
    if overrides is None:
        assert count == n
    else:
        assert 0 < count < n
        assert set(df.verdict) == {"tracked", "lost_tracking"}
    scalar = montecarlo("paper-fig3-physical", n=n, seed=seed, progress=False, overrides=overrides, engine="scalar")
    assert list(scalar.verdict) == list(df.verdict)


def test_montecarlo_rows_of_failing_runs():
    df = montecarlo("exit-water-model", n=6, seed=0, progress=False)
    assert (df.verdict == "tumbled").all() and success_rate(df) == 0.0
    # a run that cannot start is failed, with the reason
    df = montecarlo("paper-fig2", n=2, seed=0, progress=False,
                    uncertainty={"parameters": {"plant.m": {"dist": "uniform", "low": -2.0, "high": -1.0}}})
    assert (df.verdict == "failed").all() and all("m" in r for r in df.verdict_reason)


def test_sweep_table_and_summary_carry_verdicts(tmp_path):
    pd = pytest.importorskip("pandas")  # noqa: F841
    from hsuv import sweep
    res = sweep.run_sweep("paper-fig3", tmp_path / "sw", n=8, seed=0, progress=False,
                          overrides=["controller.type=smc"])
    t = res.table
    assert (t.verdict == "lost_tracking").all()
    summary = sweep._summary(res)
    assert summary.splitlines()[0] == "success rate 0.0 % (0 of 8 runs tracked); lost_tracking 8"
    again = sweep.load_sweep(tmp_path / "sw")
    assert list(again.table.verdict) == list(t.verdict)
    assert list(again.table.verdict_reason) == list(t.verdict_reason)


# ------------------------------------------------------------------------------------------------
# the low-level API judges by the default bounds
def test_simulate_and_simulate_closed_loop_are_judged():
    from hsuv.closed_loop import simulate_closed_loop

    model = hsuv.Model(density="physical")
    b = _core.VerdictBounds()
    gentle = hsuv.simulate(model, [20, 0, 0, 0, -150, 0], 3.0, elevator=0.01)
    assert np.abs(gentle.omega).max() <= b.max_omega and gentle.verdict == "completed" and gentle.success
    hard = hsuv.simulate(model, [20, 0, 0, 0, -150, 0], 3.0, elevator=-0.5)
    assert np.abs(hard.omega).max() > b.max_omega and hard.verdict == "tumbled" and not hard.success
    water = hsuv.controllers.adaptive_backstepping(model, controller_model="water")
    res = simulate_closed_loop(model, water, [20, 0, 0, 0, -150, 0], 10.0)
    assert np.abs(res.theta - res.theta_c).max() > b.max_theta_error and res.verdict == "tumbled"
    scheduled = hsuv.controllers.adaptive_backstepping(model, controller_model="scheduled")
    res = simulate_closed_loop(model, scheduled, [20, 0, 0, 0, -150, 0], 10.0)
    assert np.abs(res.e1[res.t >= b.settle_after]).max() <= b.max_e1_settled and res.verdict == "tracked"


def test_a_judged_trajectory_writes_its_verdict(tmp_path):
    traj = hsuv.simulate(hsuv.Model(density="physical"), [20, 0, 0, 0, -150, 0], 3.0, elevator=-0.5)
    traj.to_csv(tmp_path / "open.csv")
    first = (tmp_path / "open.csv").read_text().splitlines()[0]
    assert first == "# verdict: tumbled"
    traj.to_npz(tmp_path / "open.npz")
    assert str(np.load(tmp_path / "open.npz")["verdict"]) == "tumbled"
