"""SciPy's own solve_ivp test cases (scipy/integrate/_ivp/tests/test_ivp.py), ported to the generic
solver hsuv._core.solve_ode (DOPRI5 = SciPy's RK45) with SciPy's tolerances and bounds, for every
feature solve_ode offers: forward and backward integration, max_step, first_step, events with
direction and terminal (bool or a count), the interval bound, empty and zero-length problems.
What it does not offer is refused clearly (complex values, more than kMaxStateDim states);
dense_output, t_eval, jac, vectorized and args are not part of solve_ode, so their assertions
are left out (noted per test)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_equal

from hsuv import _core

DOPRI5 = _core.IntegratorKind.dopri5
STATUS = {_core.IntegrationStatus.success: 0, _core.IntegrationStatus.terminal_event: 1}


def solve_ivp(fun, t_span, y0, rtol=1e-3, atol=1e-6, max_step=math.inf, first_step=None, events=None):
    """SciPy's call on solve_ode: SciPy's default tolerances, its event attributes (terminal,
    direction), and its result layout (y of shape (n, len(t)), t_events / y_events per event)."""
    if events is not None and callable(events):
        events = [events]
    evs = list(events or [])
    kw = {}
    if evs:
        kw = dict(events=evs, directions=[int(np.sign(getattr(e, "direction", 0))) for e in evs],
                  terminal=[getattr(e, "terminal", False) for e in evs])
    out = _core.solve_ode(fun, float(t_span[0]), y0, float(t_span[1]), DOPRI5, rtol=rtol, atol=atol,
                          h_max=max_step, first_step=first_step, **kw)
    t = np.asarray(out["t"])
    y = np.asarray(out["y"]).reshape(len(t), -1).T
    t_events = y_events = None
    if evs:
        t_events = [np.array([e[1] for e in out["events"] if e[0] == i]) for i in range(len(evs))]
        y_events = [np.array([e[2] for e in out["events"] if e[0] == i]) for i in range(len(evs))]
        y_events = [ye if ye.size else np.empty((0,)) for ye in y_events]
    status = STATUS.get(out["status"], -1)
    return SimpleNamespace(t=t, y=y, t_events=t_events, y_events=y_events, status=status, success=status >= 0,
                           nfev=out["n_rhs"], message=out["message"])


# --- SciPy's problems ----------------------------------------------------------------------------

def fun_zero(t, y):
    return np.zeros_like(y)


def fun_rational(t, y):
    return np.array([y[1] / t, y[1] * (y[0] + 2 * y[1] - 1) / (t * (y[0] - 1))])


def sol_rational(t):
    return np.asarray((t / (t + 10), 10 * t / (t + 10) ** 2))


def fun_complex(t, y):
    return -y


def compute_error(y, y_true, rtol, atol):
    e = (y - y_true) / (atol + rtol * np.abs(y_true))
    return np.linalg.norm(e, axis=0) / np.sqrt(e.shape[0])


# --- ported tests ------------------------------------------------------------------------------------

def test_duplicate_timestamps():
    def upward_cannon(t, y):
        return [y[1], -9.80665]

    def hit_ground(t, y):
        return y[0]

    hit_ground.terminal = True
    hit_ground.direction = -1
    sol = solve_ivp(upward_cannon, [0, np.inf], [0, 0.01], max_step=0.05 * 0.001 / 9.80665, events=hit_ground)
    # (sol.sol(0.01): no dense output)
    assert_allclose(sol.t_events, np.asarray([[0.00203943]]), rtol=1e-5, atol=1e-8)
    assert_allclose(sol.y_events, [np.asarray([[0.0, -0.01]])], atol=1e-9)
    assert sol.success
    assert_equal(sol.status, 1)


@pytest.mark.parametrize("t_span", [[5, 9], [5, 1]])
def test_integration(t_span):
    rtol, atol = 1e-3, 1e-6
    res = solve_ivp(fun_rational, t_span, [1 / 3, 2 / 9], rtol=rtol, atol=atol)
    assert_equal(res.t[0], t_span[0])
    assert res.t_events is None and res.y_events is None
    assert res.success
    assert_equal(res.status, 0)
    assert res.nfev < 40
    e = compute_error(res.y, sol_rational(res.t), rtol, atol)
    assert np.all(e < 5)
    # (res.sol(...): no dense output)


def test_integration_complex_refused():
    # SciPy integrates complex systems; solve_ode is real only and says so (no silent loss of
    # the imaginary part).
    with pytest.raises(TypeError, match="complex"):
        solve_ivp(fun_complex, [0, 1], [0.5 + 1j])
    with pytest.raises(TypeError, match="complex"):
        solve_ivp(lambda t, y: (1 + 1j) * y, [0, 1], [0.5])


def event_rational_1(t, y):
    return y[0] - y[1] ** 0.7


def event_rational_2(t, y):
    return y[1] ** 0.6 - y[0]


def event_rational_3(t, y):
    return t - 7.4


@pytest.fixture
def events():
    e1, e2, e3 = (lambda t, y: event_rational_1(t, y)), (lambda t, y: event_rational_2(t, y)), \
        (lambda t, y: event_rational_3(t, y))
    e3.terminal = True
    return e1, e2, e3


def test_events(events):
    e1, e2, e3 = events
    res = solve_ivp(fun_rational, [5, 8], [1 / 3, 2 / 9], events=(e1, e2))
    assert_equal(res.status, 0)
    assert_equal(res.t_events[0].size, 1)
    assert_equal(res.t_events[1].size, 1)
    assert 5.3 < res.t_events[0][0] < 5.7
    assert 7.3 < res.t_events[1][0] < 7.7
    assert_equal(res.y_events[0].shape, (1, 2))
    assert_equal(res.y_events[1].shape, (1, 2))
    assert np.isclose(event_rational_1(res.t_events[0][0], res.y_events[0][0]), 0)
    assert np.isclose(event_rational_2(res.t_events[1][0], res.y_events[1][0]), 0)

    e1.direction = e2.direction = 1
    res = solve_ivp(fun_rational, [5, 8], [1 / 3, 2 / 9], events=(e1, e2))
    assert_equal(res.status, 0)
    assert_equal(res.t_events[0].size, 1)
    assert_equal(res.t_events[1].size, 0)
    assert 5.3 < res.t_events[0][0] < 5.7
    assert_equal(res.y_events[0].shape, (1, 2))
    assert_equal(res.y_events[1].shape, (0,))
    assert np.isclose(event_rational_1(res.t_events[0][0], res.y_events[0][0]), 0)

    e1.direction = e2.direction = -1
    res = solve_ivp(fun_rational, [5, 8], [1 / 3, 2 / 9], events=(e1, e2))
    assert_equal(res.status, 0)
    assert_equal(res.t_events[0].size, 0)
    assert_equal(res.t_events[1].size, 1)
    assert 7.3 < res.t_events[1][0] < 7.7
    assert_equal(res.y_events[0].shape, (0,))
    assert_equal(res.y_events[1].shape, (1, 2))
    assert np.isclose(event_rational_2(res.t_events[1][0], res.y_events[1][0]), 0)

    e1.direction = e2.direction = 0
    res = solve_ivp(fun_rational, [5, 8], [1 / 3, 2 / 9], events=(e1, e2, e3))
    assert_equal(res.status, 1)
    assert_equal(res.t_events[0].size, 1)
    assert_equal(res.t_events[1].size, 0)
    assert_equal(res.t_events[2].size, 1)
    assert 5.3 < res.t_events[0][0] < 5.7
    assert 7.3 < res.t_events[2][0] < 7.5
    assert_equal(res.y_events[0].shape, (1, 2))
    assert_equal(res.y_events[1].shape, (0,))
    assert_equal(res.y_events[2].shape, (1, 2))
    assert np.isclose(event_rational_1(res.t_events[0][0], res.y_events[0][0]), 0)
    assert np.isclose(event_rational_3(res.t_events[2][0], res.y_events[2][0]), 0)

    res = solve_ivp(fun_rational, [5, 8], [1 / 3, 2 / 9], events=e1)
    assert_equal(res.status, 0)
    assert_equal(res.t_events[0].size, 1)
    assert 5.3 < res.t_events[0][0] < 5.7
    assert_equal(res.y_events[0].shape, (1, 2))
    assert np.isclose(event_rational_1(res.t_events[0][0], res.y_events[0][0]), 0)
    # (interpolants after a terminal event: no dense output) -- the event state matches the solution
    assert np.allclose(sol_rational(res.t_events[0][0]), res.y_events[0][0], rtol=1e-3, atol=1e-6)


def test_events_backward(events):
    e1, e2, e3 = events
    res = solve_ivp(fun_rational, [8, 5], [4 / 9, 20 / 81], events=(e1, e2))
    assert_equal(res.status, 0)
    assert_equal(res.t_events[0].size, 1)
    assert_equal(res.t_events[1].size, 1)
    assert 5.3 < res.t_events[0][0] < 5.7
    assert 7.3 < res.t_events[1][0] < 7.7
    assert_equal(res.y_events[0].shape, (1, 2))
    assert_equal(res.y_events[1].shape, (1, 2))
    assert np.isclose(event_rational_1(res.t_events[0][0], res.y_events[0][0]), 0)
    assert np.isclose(event_rational_2(res.t_events[1][0], res.y_events[1][0]), 0)

    e1.direction = e2.direction = -1
    res = solve_ivp(fun_rational, [8, 5], [4 / 9, 20 / 81], events=(e1, e2))
    assert_equal(res.status, 0)
    assert_equal(res.t_events[0].size, 1)
    assert_equal(res.t_events[1].size, 0)
    assert 5.3 < res.t_events[0][0] < 5.7
    assert_equal(res.y_events[0].shape, (1, 2))
    assert_equal(res.y_events[1].shape, (0,))
    assert np.isclose(event_rational_1(res.t_events[0][0], res.y_events[0][0]), 0)

    e1.direction = e2.direction = 1
    res = solve_ivp(fun_rational, [8, 5], [4 / 9, 20 / 81], events=(e1, e2))
    assert_equal(res.status, 0)
    assert_equal(res.t_events[0].size, 0)
    assert_equal(res.t_events[1].size, 1)
    assert 7.3 < res.t_events[1][0] < 7.7
    assert_equal(res.y_events[0].shape, (0,))
    assert_equal(res.y_events[1].shape, (1, 2))
    assert np.isclose(event_rational_2(res.t_events[1][0], res.y_events[1][0]), 0)

    e1.direction = e2.direction = 0
    res = solve_ivp(fun_rational, [8, 5], [4 / 9, 20 / 81], events=(e1, e2, e3))
    assert_equal(res.status, 1)
    assert_equal(res.t_events[0].size, 0)
    assert_equal(res.t_events[1].size, 1)
    assert_equal(res.t_events[2].size, 1)
    assert 7.3 < res.t_events[1][0] < 7.7
    assert 7.3 < res.t_events[2][0] < 7.5
    assert_equal(res.y_events[0].shape, (0,))
    assert_equal(res.y_events[1].shape, (1, 2))
    assert_equal(res.y_events[2].shape, (1, 2))
    assert np.isclose(event_rational_2(res.t_events[1][0], res.y_events[1][0]), 0)
    assert np.isclose(event_rational_3(res.t_events[2][0], res.y_events[2][0]), 0)
    assert np.allclose(sol_rational(res.t_events[1][0]), res.y_events[1][0], rtol=1e-3, atol=1e-6)
    assert np.allclose(sol_rational(res.t_events[2][0]), res.y_events[2][0], rtol=1e-3, atol=1e-6)


def test_event_state_on_the_event_surface():
    # The reported state is the dense output at the located root: g(t_event, y_event) is ~0 to
    # round-off at any tolerance (it used to be the state of a re-step, off by the interpolant's error).
    e1 = lambda t, y: event_rational_1(t, y)  # noqa: E731
    for rtol, atol in [(1e-3, 1e-6), (1e-6, 1e-9), (1e-10, 1e-12)]:
        res = solve_ivp(fun_rational, [5, 8], [1 / 3, 2 / 9], rtol=rtol, atol=atol, events=e1)
        assert abs(event_rational_1(res.t_events[0][0], res.y_events[0][0])) < 1e-12


def test_event_tol_settable():
    def f(t, y):
        return [y[1], -y[0]]

    g = lambda t, y: y[0]  # noqa: E731
    coarse = _core.solve_ode(f, 0.0, [1.0, 0.0], 2.0, DOPRI5, events=[g], event_tol=1e-3)
    fine = _core.solve_ode(f, 0.0, [1.0, 0.0], 2.0, DOPRI5, events=[g])
    assert abs(coarse["events"][0][1] - math.pi / 2) < 2e-3
    assert abs(fine["events"][0][1] - math.pi / 2) < 1e-6  # the solver's accuracy, not the bracket's
    assert abs(coarse["events"][0][1] - fine["events"][0][1]) > 1e-12  # the tolerance acted
    with pytest.raises(ValueError, match="event_tol"):
        _core.solve_ode(f, 0.0, [1.0, 0.0], 2.0, DOPRI5, events=[g], event_tol=-1.0)


def _get_harmonic_oscillator():
    def f(t, y):
        return [y[1], -y[0]]

    def event(t, y):
        return y[0]

    return f, event


@pytest.mark.parametrize("n_events", [3, 4])
def test_event_terminal_integer(n_events):
    f, event = _get_harmonic_oscillator()
    event.terminal = n_events
    res = solve_ivp(f, (0, 100), [1, 0], events=event)
    assert len(res.t_events[0]) == n_events
    assert len(res.y_events[0]) == n_events
    assert_allclose(res.y_events[0][:, 0], 0, atol=1e-14)


def test_event_terminal_iv():
    f, event = _get_harmonic_oscillator()
    args = (f, (0, 100), [1, 0])
    event.terminal = None
    res = solve_ivp(*args, events=event)
    event.terminal = 0
    ref = solve_ivp(*args, events=event)
    assert_allclose(res.t_events, ref.t_events)
    message = "The `terminal` attribute..."
    event.terminal = -1
    with pytest.raises(ValueError, match=message):
        solve_ivp(*args, events=event)
    event.terminal = 3.5
    with pytest.raises(ValueError, match=message):
        solve_ivp(*args, events=event)


@pytest.mark.parametrize("t_span", [[5, 9], [5, 1]])
def test_max_step(t_span):
    rtol, atol = 1e-3, 1e-6
    res = solve_ivp(fun_rational, t_span, [1 / 3, 2 / 9], rtol=rtol, max_step=0.5, atol=atol)
    assert_equal(res.t[0], t_span[0])
    assert_equal(res.t[-1], t_span[-1])
    assert np.all(np.abs(np.diff(res.t)) <= 0.5 + 1e-15)
    assert res.t_events is None
    assert res.success
    assert_equal(res.status, 0)
    e = compute_error(res.y, sol_rational(res.t), rtol, atol)
    assert np.all(e < 5)
    with pytest.raises(ValueError):
        solve_ivp(fun_rational, t_span, [1 / 3, 2 / 9], max_step=-1)
    # SciPy's max_step=1e-20 solver-class case: a step below the floor fails with a message
    res = solve_ivp(fun_rational, t_span, [1 / 3, 2 / 9], rtol=rtol, atol=atol, max_step=1e-20)
    assert not res.success
    assert "step size" in res.message


@pytest.mark.parametrize("t_span", [[5, 9], [5, 1]])
def test_first_step(t_span):
    rtol, atol = 1e-3, 1e-6
    first_step = 0.1
    res = solve_ivp(fun_rational, t_span, [1 / 3, 2 / 9], rtol=rtol, max_step=0.5, atol=atol, first_step=first_step)
    assert_equal(res.t[0], t_span[0])
    assert_equal(res.t[-1], t_span[-1])
    assert_allclose(first_step, np.abs(res.t[1] - 5))
    assert res.t_events is None
    assert res.success
    assert_equal(res.status, 0)
    e = compute_error(res.y, sol_rational(res.t), rtol, atol)
    assert np.all(e < 5)
    with pytest.raises(ValueError):
        solve_ivp(fun_rational, t_span, [1 / 3, 2 / 9], first_step=-1)
    with pytest.raises(ValueError):
        solve_ivp(fun_rational, t_span, [1 / 3, 2 / 9], first_step=5)


def test_no_integration():
    sol = solve_ivp(lambda t, y: -y, [4, 4], [2, 3])
    assert sol.success
    assert_equal(sol.y[:, -1], [2, 3])


def test_empty():
    def fun(t, y):
        return np.zeros((0,))

    for t_end in (10, np.inf):
        sol = solve_ivp(fun, [0, t_end], np.zeros((0,)))
        assert sol.y.shape[0] == 0
        if np.isfinite(t_end):
            assert sol.success and sol.t[-1] == t_end


def test_integration_zero_rhs():
    result = solve_ivp(fun_zero, [0, 10], np.ones(3))
    assert result.success
    assert_equal(result.status, 0)
    assert_allclose(result.y, 1.0, rtol=1e-15)


@pytest.mark.parametrize("f0_fill", [np.nan, np.inf])
def test_initial_state_finiteness(f0_fill):
    with pytest.raises(ValueError, match="finite"):
        solve_ivp(fun_zero, [0, 10], np.full(3, f0_fill))


def test_zero_interval():
    res = solve_ivp(lambda t, y: 2 * y, (0.0, 0.0), np.array([1.0]))
    assert res.success
    assert_allclose(res.y[0, -1], 1.0)


def test_tbound_respected_small_interval():
    """SciPy's regression test for gh-17341."""
    SMALL = 1e-4

    def f(t, y):
        if t > SMALL:
            raise ValueError("Function was evaluated outside interval")
        return 2 * y

    res = solve_ivp(f, (0.0, SMALL), np.array([1]))
    assert res.success


def test_tbound_respected_larger_interval():
    """SciPy's regression test for gh-8848."""
    def V(r):
        return -11 / r + 10 * r / (0.05 + r ** 2)

    def func(t, p):
        if t < -17 or t > 2:
            raise ValueError("Function was evaluated outside interval")
        P, Q = p[0], p[1]
        r = np.exp(t)
        return np.array([r * Q, -2.0 * r * ((-0.2 - V(r)) * P + 1 / r * Q)])

    result = solve_ivp(func, (-17, 2), y0=np.array([1, -11]), max_step=0.03, atol=1e-8, rtol=1e-5)
    assert result.success


def test_tbound_respected_oscillator():
    """SciPy's regression test for gh-9198."""
    def reactions_func(t, y):
        if t > 205:
            raise ValueError("Called outside interval")
        return np.array([1.73307544e-02, 6.49376470e-06, 0.0, 0.0])

    init_state = np.array([134.08298555, 138.82348612, 100., 0.])
    result = solve_ivp(reactions_func, (100.0, 200.0), init_state.copy(), max_step=100.0)
    assert result.success


def test_tbound_respected_backward():
    def f(t, y):
        if t < 1.0 - 1e-4:
            raise ValueError("Function was evaluated outside interval")
        return 2 * y

    res = solve_ivp(f, (1.0, 1.0 - 1e-4), np.array([1.0]))
    assert res.success
    assert_allclose(res.y[0, -1], math.exp(-2e-4), rtol=1e-9)


# --- beyond SciPy's file: the refusals and limits of solve_ode ------------------------------------------

def test_backward_matches_forward():
    fwd = solve_ivp(fun_rational, [5, 9], [1 / 3, 2 / 9], rtol=1e-10, atol=1e-12)
    y9 = fwd.y[:, -1]
    bwd = solve_ivp(fun_rational, [9, 5], y9, rtol=1e-10, atol=1e-12)
    assert np.all(np.diff(bwd.t) < 0)
    assert_allclose(bwd.y[:, -1], [1 / 3, 2 / 9], rtol=1e-8)


def test_state_size_limit_is_explained():
    with pytest.raises(ValueError, match="at most 24"):
        _core.solve_ode(lambda t, y: y, 0.0, np.zeros(25), 1.0)
    res = solve_ivp(lambda t, y: -y, [0, 1], np.ones(24))
    assert res.success
    assert_allclose(res.y[:, -1], math.exp(-1), rtol=1e-5)


def test_non_real_y0_refused():
    with pytest.raises(TypeError, match="y0"):
        _core.solve_ode(lambda t, y: y, 0.0, ["a", "b"], 1.0)
