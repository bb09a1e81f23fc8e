"""Integrator tests through the binding (hsuv._core.solve_ode, a Python right-hand side):
mirrors tests/cpp/test_integrators.cpp by name. Exact solutions and SciPy are the references."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hsuv import _core

RK4, DOPRI5 = _core.IntegratorKind.rk4, _core.IntegratorKind.dopri5


def solve(fun, y0, t_end, method=DOPRI5, **kw):
    return _core.solve_ode(lambda t, y: np.asarray(fun(t, y), dtype=float), 0.0, np.asarray(y0, float), t_end,
                           method, **kw)


def a3(t, y):
    return [y[0] * math.cos(t)]


def test_rk4_order_by_step_halving():
    errs = [abs(solve(a3, [1.0], 2.0, RK4, dt=h)["y"][-1, 0] - math.exp(math.sin(2.0))) for h in (0.1, 0.05)]
    order = math.log2(errs[0] / errs[1])
    assert abs(order - 4.0) < 0.3, order


def test_dopri5_order_by_step_halving_with_fixed_step():
    # Huge tolerances: every step accepted; h_max fixes the step.
    errs = []
    for h in (0.1, 0.05):
        r = solve(a3, [1.0], 2.0, DOPRI5, rtol=1e3, atol=1e3, h_max=h)
        errs.append(abs(r["y"][-1, 0] - math.exp(math.sin(2.0))))
    order = math.log2(errs[0] / errs[1])
    assert abs(order - 5.0) < 0.4, order


DETEST_A = {
    "A1": (lambda t, y: [-y[0]], 1.0, lambda t: math.exp(-t)),
    "A2": (lambda t, y: [-0.5 * y[0] ** 3], 1.0, lambda t: 1.0 / math.sqrt(t + 1.0)),
    "A3": (a3, 1.0, lambda t: math.exp(math.sin(t))),
    "A4": (lambda t, y: [0.25 * y[0] * (1.0 - y[0] / 20.0)], 1.0, lambda t: 20.0 / (1.0 + 19.0 * math.exp(-t / 4.0))),
}


@pytest.mark.parametrize("name", sorted(DETEST_A))
def test_detest_class_a_at_tight_tolerance(name):
    f, y0, exact = DETEST_A[name]
    r = solve(f, [y0], 20.0, rtol=1e-10, atol=1e-10)
    err = max(abs(y[0] - exact(t)) for t, y in zip(r["t"], r["y"]))
    assert err < 5e-9, err
    assert r["status"] == _core.IntegrationStatus.success


@pytest.mark.parametrize("name", sorted(DETEST_A))
def test_detest_class_a_error_decreases_with_tolerance(name):
    f, y0, exact = DETEST_A[name]
    errs = [abs(solve(f, [y0], 20.0, rtol=tol, atol=tol)["y"][-1, 0] - exact(20.0)) for tol in (1e-4, 1e-7, 1e-10)]
    assert errs[0] > errs[1] > errs[2], errs


def kepler(t, y):
    r3 = (y[0] ** 2 + y[1] ** 2) ** 1.5
    return [y[2], y[3], -y[0] / r3, -y[1] / r3]


def kepler_exact(e, t):
    E = t
    for _ in range(60):  # Newton on Kepler's equation E - e sin E = t (period 2 pi)
        E -= (E - e * math.sin(E) - t) / (1.0 - e * math.cos(E))
    return [math.cos(E) - e, math.sqrt(1.0 - e * e) * math.sin(E)]


@pytest.mark.parametrize("e,bound", [(0.1, 1e-7), (0.3, 2e-7), (0.5, 3e-7), (0.7, 1e-6), (0.9, 2e-5)])
def test_detest_class_d_kepler_orbits(e, bound):
    y0 = [1.0 - e, 0.0, 0.0, math.sqrt((1.0 + e) / (1.0 - e))]
    r = solve(kepler, y0, 20.0, rtol=1e-10, atol=1e-10)
    err = np.abs(r["y"][-1, :2] - kepler_exact(e, 20.0)).max()
    ref = solve_ivp(kepler, (0, 20), y0, method="RK45", rtol=1e-10, atol=1e-10).y[:2, -1]
    err_scipy = np.abs(ref - kepler_exact(e, 20.0)).max()
    assert err < bound, (err, err_scipy)
    assert err < 10 * err_scipy + 1e-9, (err, err_scipy)  # no worse than SciPy's RK45 at the same tolerance


def test_arenstorf_returns_to_start_after_one_period():
    mu = 0.012277471
    mu2 = 1.0 - mu
    T = 17.0652165601579625588917206249

    def f(t, y):
        d1 = ((y[0] + mu) ** 2 + y[1] ** 2) ** 1.5
        d2 = ((y[0] - mu2) ** 2 + y[1] ** 2) ** 1.5
        return [y[2], y[3], y[0] + 2 * y[3] - mu2 * (y[0] + mu) / d1 - mu * (y[0] - mu2) / d2,
                y[1] - 2 * y[2] - mu2 * y[1] / d1 - mu * y[1] / d2]

    y0 = [0.994, 0.0, 0.0, -2.00158510637908252240537862224]
    r = solve(f, y0, T, rtol=1e-10, atol=1e-10)
    assert np.abs(r["y"][-1] - y0).max() < 1e-5


@pytest.mark.parametrize("method,kw", [(DOPRI5, {}), (RK4, {"dt": 0.01})])
def test_events_terminal_event_located(method, kw):
    g, v0, h0 = 9.81, 3.0, 10.0
    r = solve(lambda t, y: [y[1], -g], [h0, v0], 10.0, method, events=[lambda t, y: y[0]],
              directions=[-1], terminal=[True], **kw)
    t_hit = (v0 + math.sqrt(v0 * v0 + 2 * g * h0)) / g
    assert r["status"] == _core.IntegrationStatus.terminal_event
    assert abs(r["t"][-1] - t_hit) < 1e-9
    assert len(r["events"]) == 1 and abs(r["events"][0][1] - t_hit) < 1e-9


def test_events_direction_filtering():
    # y = sin(t): rising zeros at 2 pi k, falling at pi + 2 pi k.
    f = lambda t, y: [math.cos(t)]  # noqa: E731
    up = solve(f, [0.0], 10.0, events=[lambda t, y: y[0]], directions=[1], rtol=1e-10, atol=1e-12)
    down = solve(f, [0.0], 10.0, events=[lambda t, y: y[0]], directions=[-1], rtol=1e-10, atol=1e-12)
    assert [round(e[1], 6) for e in up["events"]] == [round(2 * math.pi, 6)]
    assert [round(e[1], 6) for e in down["events"]] == [round(math.pi, 6), round(3 * math.pi, 6)]


def test_events_two_roots_inside_one_step_found_in_order():
    a, b = 0.30, 0.70  # y = t: g = (y - a)(y - b); y is linear, so DOPRI5 takes one big step over both
    r = solve(lambda t, y: [1.0], [0.0], 1.0, events=[lambda t, y: (y[0] - a) * (y[0] - b)])
    times = [e[1] for e in r["events"]]
    steps = list(zip(r["t"][:-1], r["t"][1:]))
    assert any(t0 < a and b < t1 for t0, t1 in steps), steps  # both roots inside one step
    assert len(times) == 2 and abs(times[0] - a) < 1e-9 and abs(times[1] - b) < 1e-9


def test_integrators_blow_up_stops_near_singularity():
    r = solve(lambda t, y: [y[0] ** 2], [1.0], 2.0)
    assert r["status"] != _core.IntegrationStatus.success
    assert r["message"]
    assert 0.99 < r["t"][-1] < 1.01


def test_integrators_bad_input():
    with pytest.raises(ValueError):
        _core.solve_ode(lambda t, y: y, 0.0, np.zeros(30), 1.0)
    with pytest.raises(ValueError):
        _core.solve_ode(lambda t, y: y, 0.0, np.ones(1), 1.0, DOPRI5, events=[lambda t, y: y[0]], directions=[1, 1])
    with pytest.raises(ValueError, match="rtol"):
        _core.solve_ode(lambda t, y: -y, 0.0, np.ones(1), 1.0, DOPRI5, rtol=-1.0)
