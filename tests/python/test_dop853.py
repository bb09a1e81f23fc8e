"""DOP853 through the Python package: selectable wherever DOPRI5 is, and checked against SciPy's
solve_ivp(method="DOP853") -- on the paper-fig2 closed loop (the pure-Python closed loop of
closed_loop_reference.py at rtol 1e-12) and on small problems through hsuv._core.solve_ode.
Measured numbers are in the assertion messages and printed with ``pytest -s``."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hsuv
from hsuv import _core

import closed_loop_reference as clref

DOP853, DOPRI5 = _core.IntegratorKind.dop853, _core.IntegratorKind.dopri5
STATES = ("v", "alpha", "omega", "theta", "x0", "y0")


@pytest.fixture(scope="module")
def scipy_fig2():
    return clref.paper_fig2("DOP853", 1e-12, 1e-12)


def fig2_states(res):
    return np.column_stack([np.asarray(res[c], dtype=float) for c in STATES])


def test_paper_fig2_matches_scipy_dop853(scipy_fig2):
    states_ref, events_ref, _ = scipy_fig2
    scen = hsuv.load_scenario("paper-fig2")
    res = scen.run(integrator="dop853", rtol=1e-10, atol=1e-12, t_eval=clref.GRID)
    assert res.ok, res.message
    err = np.abs(fig2_states(res) - states_ref).max(axis=0)
    print(f"\nDOP853 1e-10 vs solve_ivp DOP853 1e-12, max error per state {err}")
    # measured: theta 4.1e-12 rad, omega 5.0e-11 rad/s, y0 2.9e-11 m
    assert err[3] < 1e-10, err
    assert err.max() < 1e-9, err
    nose, tail = ([e.t for e in res.events if e.name == name][0]
                  for name in ("nose_reaches_surface", "tail_leaves_surface"))
    print(f"events: nose {nose - events_ref[0]:.1e} s, tail {tail - events_ref[1]:.1e} s off SciPy's")
    assert abs(nose - events_ref[0]) < 1e-10  # measured 5.9e-13 s
    assert abs(tail - events_ref[1]) < 1e-10


def test_paper_fig2_fewer_rhs_than_dopri5_at_equal_tolerance():
    scen = hsuv.load_scenario("paper-fig2")
    n = {i: scen.run(integrator=i, rtol=1e-10, atol=1e-12).n_rhs for i in ("dopri5", "dop853")}
    print(f"\nRHS at rtol 1e-10: {n}")
    assert n["dop853"] < 0.7 * n["dopri5"], n


def test_dop853_is_selectable_everywhere():
    o = _core.SimulationOptions()
    o.integrator = DOP853
    assert o.integrator.name == "dop853"
    model = hsuv.Model(hsuv.presets.torpedo_533())
    tr = hsuv.simulate(model, [20.0, 0.0, 0.0, 0.05, -20.0, 0.0], 2.0, elevator=0.02, integrator="dop853",
                       rtol=1e-10, atol=1e-10)
    assert [e.name for e in tr.events][:3] == ["nose_reaches_surface", "cb_crosses_surface", "tail_leaves_surface"]
    scen = hsuv.load_scenario("paper-fig2")
    assert scen.with_overrides({"simulation": {"integrator": "dop853", "rtol": 1e-9}}).run().ok


def test_integrator_keys_follow_the_integrator():
    scen = hsuv.load_scenario("paper-fig2")
    with pytest.raises(ValueError, match="dt does nothing for integrator 'dop853'"):
        scen.with_overrides({"simulation": {"integrator": "dop853", "dt": 1e-3}})
    # rtol belongs to both adaptive integrators: accepted for each
    for integrator in ("dopri5", "dop853"):
        assert scen.with_overrides({"simulation": {"integrator": integrator, "rtol": 1e-9}}) is not None
    with pytest.raises(ValueError, match="'dopri5' and 'dop853'"):
        scen.with_overrides({"simulation": {"integrator": "rk4", "rtol": 1e-9}})


def solve(fun, y0, t_end, method=DOP853, **kw):
    return _core.solve_ode(lambda t, y: np.asarray(fun(t, y), dtype=float), 0.0, np.asarray(y0, float), t_end,
                           method, **kw)


def arenstorf(t, y):
    mu, mu1 = 0.012277471, 1.0 - 0.012277471
    d1 = ((y[0] + mu) ** 2 + y[1] ** 2) ** 1.5
    d2 = ((y[0] - mu1) ** 2 + y[1] ** 2) ** 1.5
    return [y[2], y[3], y[0] + 2 * y[3] - mu1 * (y[0] + mu) / d1 - mu * (y[0] - mu1) / d2,
            y[1] - 2 * y[2] - mu1 * y[1] / d1 - mu * y[1] / d2]


def test_solve_ode_arenstorf_like_scipy():
    period = 17.0652165601579625588917206249
    y0 = [0.994, 0.0, 0.0, -2.00158510637908252240537862224]
    r = solve(arenstorf, y0, period, rtol=1e-10, atol=1e-10)
    s = solve_ivp(arenstorf, (0.0, period), y0, method="DOP853", rtol=1e-10, atol=1e-10)
    err, err_scipy = np.abs(r["y"][-1] - y0).max(), np.abs(s.y[:, -1] - y0).max()
    print(f"\nArenstorf 1e-10: hsuv error {err:.1e} ({r['n_rhs']} RHS), scipy {err_scipy:.1e} ({s.nfev} RHS)")
    assert err < 1e-5 and err < 10 * err_scipy
    assert r["n_rhs"] < 1.3 * s.nfev


def test_solve_ode_harmonic_oscillator_and_event():
    # x'' = -x from (1, 0): x = cos t, zero crossings (falling) at pi/2 + 2 pi k.
    r = solve(lambda t, y: [y[1], -y[0]], [1.0, 0.0], 20.0, rtol=1e-12, atol=1e-12,
              events=[lambda t, y: y[0]], directions=[-1])
    t = np.asarray(r["t"])
    assert np.abs(r["y"][:, 0] - np.cos(t)).max() < 1e-10
    times = [e[1] for e in r["events"]]
    exact = [math.pi / 2 + 2 * math.pi * k for k in range(3)]  # the 4th is past t = 20
    assert np.abs(np.array(times) - exact).max() < 1e-10, times
    for e in r["events"]:
        assert abs(e[2][0]) < 1e-12  # the event state is the dense output at the root


def test_solve_ode_dop853_order_by_step_halving():
    errs = []
    for h in (0.4, 0.2):
        r = solve(lambda t, y: [y[0] * math.cos(t)], [1.0], 10.0, rtol=1e10, atol=1e10, h_max=h, first_step=h)
        errs.append(np.abs(r["y"][:, 0] - np.exp(np.sin(r["t"]))).max())
    order = math.log2(errs[0] / errs[1])
    assert abs(order - 8.0) < 0.5, (order, errs)


def test_cli_runs_dop853(tmp_path):
    import os
    import subprocess
    import sys
    p = subprocess.run([sys.executable, "-m", "hsuv", "run", "paper-fig2", "--integrator", "dop853", "--out", "f.npz",
                        "--set", "simulation.t_end=2"], capture_output=True, text=True, cwd=tmp_path,
                       env={**os.environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 0, p.stderr
    assert "dop853" in p.stdout
    z = np.load(tmp_path / "f.npz")
    assert z["t"][-1] == pytest.approx(2.0)
