"""hsuv.simulate against the independent piecewise solve_ivp(DOP853) reference.

Scenario: torpedo_533 from x = [20, 0, 0, 0.05, -20, 0] (nose almost up, CB 20 m deep) through
the water exit (nose at ~0.74 s, CB at ~0.85 s, tail at ~0.96 s) to t_end = 3 s with a constant
elevator of 0.02 rad. The reference integrates at rtol = atol = 1e-11 and stops at every surface
event (sigma has kinks there); its own error is ~1e-10 (checked against rtol 1e-13 below).
Measured numbers are printed in the assertion messages and with ``pytest -s``.
"""
import math

import numpy as np
import pytest

import reference_plant as rp

X0 = [20.0, 0.0, 0.0, 0.05, -20.0, 0.0]
T_END = 3.0
T_EVAL = np.linspace(0.0, T_END, 601)
DELTA = 0.02
COLUMNS = ("v", "alpha", "omega", "theta", "x0", "y0")

# bounds (measured numbers in the messages; see the module docstring)
STATE_TOL_DOPRI5 = 1e-6     # max |x_hsuv - x_ref| over the grid, all six states, dopri5 1e-10
DOPRI5_TRACKS_TOL = 1e-8    # the same, but required to follow rtol = atol = 1e-10 (x100 margin)
EVENT_TOL = 1e-7            # s
STATE_TOL_RK4 = 1e-5        # rk4, dt = 1e-3 (steps stop at the events, so no kink is crossed)

_REF_CACHE = {}


@pytest.fixture(scope="module")
def hsuv():
    return pytest.importorskip("hsuv")


def torpedo(hsuv):
    return hsuv.presets.torpedo_533(), hsuv.presets.torpedo_533_environment()


def reference(exit_model="wetted_length", kappa=0.0, density="physical", t_eval=None,
              elevator=DELTA, key=None):
    """Reference trajectory of the torpedo scenario (own parameter transcription)."""
    t_eval = T_EVAL if t_eval is None else np.asarray(t_eval, dtype=float)
    ck = (exit_model, kappa, density, t_eval.tobytes(), key if key is not None else elevator)
    if ck not in _REF_CACHE:
        _REF_CACHE[ck] = rp.simulate(rp.torpedo_533(), rp.torpedo_533_environment(), X0, T_END,
                                     elevator=elevator, t_eval=t_eval, exit_model=exit_model,
                                     density=density, kappa=kappa)
    return _REF_CACHE[ck]


def states_of(tr):
    return np.column_stack([np.asarray(getattr(tr, c), dtype=float) for c in COLUMNS])


def max_state_diff(tr, ref):
    d = np.abs(states_of(tr) - ref.x)
    return float(d.max()), d.max(axis=0)


def event_dict(events):
    out = {}
    for ev in events:
        out.setdefault(ev.name, ev)
    return out


# ---------------------------------------------------------------------------------------------
# the reference on its own
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kappa", [0.0, 1.0])
def test_reference_is_converged(kappa):
    a = reference(kappa=kappa)
    b = rp.simulate(rp.torpedo_533(), rp.torpedo_533_environment(), X0, T_END, DELTA,
                    t_eval=T_EVAL, kappa=kappa, rtol=1e-13, atol=1e-13)
    assert np.abs(a.x - b.x).max() < 1e-9
    assert [e.name for e in a.events] == list(rp.EVENT_NAMES)
    for ea, eb in zip(a.events, b.events):
        assert abs(ea.t - eb.t) < 1e-11
    # the exact solution does not depend on how the kinks themselves are evaluated: the
    # stateless clipped sigma (less efficient at the restarts) converges to the same answer
    c = rp.simulate(rp.torpedo_533(), rp.torpedo_533_environment(), X0, T_END, DELTA,
                    t_eval=T_EVAL, kappa=kappa, rtol=1e-13, atol=1e-13, phase_locked=False)
    assert np.abs(c.x - b.x).max() < 1e-9


@pytest.mark.parametrize("kappa,expected", [(0.0, "loses"), (0.5, "conserves"), (1.0, "gains")])
def test_reference_energy_through_exit(kappa, expected):
    """With no external forces E = nu^T M(sigma) nu / 2 obeys
    E_dot = (1/2 - kappa) sigma_dot nu^T Lambda_w nu: conserved for kappa = 1/2."""
    p = dict(rp.torpedo_533(), thrust=0.0)
    vac = rp.environment(rho_water=0.0, rho_air=0.0, g=0.0)
    tr = rp.simulate(p, vac, [20, 0.05, 0.1, 0.05, -5, 0], 1.0, 0.0,
                     t_eval=np.linspace(0, 1, 101), kappa=kappa)
    E = np.array([rp.energy(rp.paper_to_body(x), p, s) for x, s in zip(tr.x, tr.sigma)])
    change = E[-1] / E[0] - 1.0
    if expected == "conserves":
        assert abs(change) < 1e-9, change
    elif expected == "loses":
        assert change < -0.01
    else:
        assert change > 0.01


def test_reference_switch_jump_conserves_generalised_momentum():
    p = rp.torpedo_533()
    nu = np.array([26.3, -0.0137, -0.099])
    nup = rp.switch_jump(nu, p, 1.0)
    np.testing.assert_allclose(rp.mass_matrix(p, 0.0) @ nup, rp.mass_matrix(p, 1.0) @ nu,
                               rtol=1e-13)
    # general kappa integrates d nu/d sigma; at kappa = 1 it must agree with the closed form
    nup_ode = rp.switch_jump(nu, p, 1.0 - 1e-15)
    np.testing.assert_allclose(nup_ode, nup, rtol=1e-9)


# ---------------------------------------------------------------------------------------------
# dopri5 and rk4 against the reference, smooth exit
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kappa", [0.0, 1.0])
def test_dopri5_matches_reference(hsuv, kappa):
    veh, env = torpedo(hsuv)
    model = hsuv.Model(veh, env, exit_model="wetted_length", density="physical", kappa=kappa)
    tr = hsuv.simulate(model, X0, T_END, elevator=DELTA, integrator="dopri5", rtol=1e-10,
                       atol=1e-10, t_eval=T_EVAL)
    ref = reference(kappa=kappa)
    assert np.array_equal(np.asarray(tr.t), T_EVAL), "rows must be exactly at t_eval"
    worst, per = max_state_diff(tr, ref)
    print(f"\ndopri5 kappa={kappa}: max |x - x_ref| = {worst:.3e}  per state {per}")
    assert worst < STATE_TOL_DOPRI5, f"max state diff {worst:.3e} (per state {per})"

    evs = event_dict(tr.events)
    assert set(evs) == set(rp.EVENT_NAMES), [e.name for e in tr.events]
    assert [e.name for e in tr.events][:3] == list(rp.EVENT_NAMES)
    for rev in ref.events:
        ev = evs[rev.name]
        dt = abs(ev.t - rev.t)
        print(f"  event {rev.name}: t = {ev.t:.12f}, ref {rev.t:.12f}, |dt| = {dt:.2e}")
        assert dt < EVENT_TOL, f"{rev.name}: hsuv {ev.t!r} ref {rev.t!r} |dt| {dt:.3e}"
        st = np.asarray(ev.state, dtype=float)
        assert st.shape == (6,)
        assert np.abs(st - rev.state).max() < STATE_TOL_DOPRI5, (rev.name, st, rev.state)
    # where the events are geometrically
    L = veh.L
    nose = evs["nose_reaches_surface"].state
    tail = evs["tail_leaves_surface"].state
    assert nose[4] + 0.5 * L * abs(math.cos(nose[3])) == pytest.approx(env.x_s, abs=1e-7)
    assert tail[4] - 0.5 * L * abs(math.cos(tail[3])) == pytest.approx(env.x_s, abs=1e-7)
    assert evs["cb_crosses_surface"].state[4] == pytest.approx(env.x_s, abs=1e-7)

    # sigma, regime and elevator columns
    x = states_of(tr)
    sig = np.asarray(tr.sigma, dtype=float)
    sig_own = np.clip(0.5 + (env.x_s - x[:, 4]) / (L * np.abs(np.cos(x[:, 3]))), 0, 1)
    np.testing.assert_allclose(sig, sig_own, atol=1e-12)
    np.testing.assert_allclose(sig, ref.sigma, atol=1e-6)
    regime = np.asarray(tr.regime)
    np.testing.assert_array_equal(regime, np.where(sig >= 1, 0, np.where(sig <= 0, 2, 1)))
    assert np.all(np.diff(regime) >= 0) and regime[0] == 0 and regime[-1] == 2
    np.testing.assert_allclose(np.asarray(tr.delta_e, dtype=float), DELTA, rtol=0, atol=0)


@pytest.mark.parametrize("kappa", [0.0, 0.5, 1.0])
def test_dopri5_error_tracks_tolerance_through_the_crossing(hsuv, kappa):
    """With rtol = atol = 1e-10 the global error must stay near the tolerance. With kappa > 0
    sigma_dot jumps at the nose and tail events; a stage evaluated exactly on the event (raw
    sigma == 1 at the nose, -2e-16 at the tail) must use the one-sided value of the segment
    being integrated (the crossing), not the clipped sigma_dot = 0."""
    veh, env = torpedo(hsuv)
    model = hsuv.Model(veh, env, kappa=kappa)
    tr = hsuv.simulate(model, X0, T_END, elevator=DELTA, integrator="dopri5", rtol=1e-10,
                       atol=1e-10, t_eval=T_EVAL)
    worst, per = max_state_diff(tr, reference(kappa=kappa))
    print(f"\ndopri5 1e-10 kappa={kappa}: max |x - x_ref| = {worst:.3e}")
    assert worst < DOPRI5_TRACKS_TOL, f"max state diff {worst:.3e} (per state {per})"


@pytest.mark.parametrize("kappa", [0.0, 0.5, 1.0])
def test_rk4_matches_reference(hsuv, kappa):
    tol = STATE_TOL_RK4
    veh, env = torpedo(hsuv)
    model = hsuv.Model(veh, env, kappa=kappa)
    tr = hsuv.simulate(model, X0, T_END, elevator=DELTA, integrator="rk4", dt=1e-3)
    t = np.asarray(tr.t, dtype=float)
    assert t[0] == 0.0 and t[-1] == pytest.approx(T_END, abs=1e-12)
    assert len(t) >= 3001
    ref = reference(kappa=kappa, t_eval=t)
    worst, per = max_state_diff(tr, ref)
    print(f"\nrk4 dt=1e-3 kappa={kappa}: max |x - x_ref| = {worst:.3e}  per state {per}")
    assert worst < tol, f"max state diff {worst:.3e} (per state {per})"
    evs = event_dict(tr.events)
    for rev in ref.events:
        assert rev.name in evs
        assert abs(evs[rev.name].t - rev.t) < 1e-5, (rev.name, evs[rev.name].t, rev.t)


def test_rk4_converges_at_fourth_order_on_the_submerged_part(hsuv):
    veh, env = torpedo(hsuv)
    model = hsuv.Model(veh, env)
    ref = reference(t_eval=np.array([0.0, 0.6]), key="sub")
    errs = []
    for dt in (0.04, 0.02):
        tr = hsuv.simulate(model, X0, 0.6, elevator=DELTA, integrator="rk4", dt=dt)
        errs.append(np.abs(states_of(tr)[-1] - ref.x[-1]).max())
    order = math.log2(errs[0] / errs[1])
    assert 3.6 < order < 4.4, (errs, order)


# ---------------------------------------------------------------------------------------------
# switch model: event-located jump
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kappa", [0.0, 1.0])
def test_switch_model_matches_reference(hsuv, kappa):
    veh, env = torpedo(hsuv)
    model = hsuv.Model(veh, env, exit_model="switch", density="physical", kappa=kappa)
    ref0 = reference("switch", kappa)
    t_cb = next(e.t for e in ref0.events if e.name == "cb_crosses_surface")
    h = 1e-8
    t_eval = np.sort(np.concatenate([T_EVAL, [t_cb - h, t_cb + h]]))
    ref = reference("switch", kappa, t_eval=t_eval)
    tr = hsuv.simulate(model, X0, T_END, elevator=DELTA, integrator="dopri5", rtol=1e-10,
                       atol=1e-10, t_eval=t_eval)
    assert np.array_equal(np.asarray(tr.t), t_eval)
    worst, per = max_state_diff(tr, ref)
    print(f"\nswitch kappa={kappa}: max |x - x_ref| = {worst:.3e}  per state {per}")
    assert worst < STATE_TOL_DOPRI5, f"max state diff {worst:.3e} (per state {per})"

    evs = event_dict(tr.events)
    assert "cb_crosses_surface" in evs
    ev = evs["cb_crosses_surface"]
    rev = next(e for e in ref.events if e.name == "cb_crosses_surface")
    assert abs(ev.t - rev.t) < EVENT_TOL, (ev.t, rev.t)
    st = np.asarray(ev.state, dtype=float)
    assert (np.abs(st - rev.state).max() < 1e-6 or np.abs(st - rev.state_after).max() < 1e-6), \
        (st, rev.state, rev.state_after)

    # the jump, read from the trajectory just before and just after the crossing
    x = states_of(tr)
    i = int(np.searchsorted(t_eval, t_cb - h))
    before, after = rp.paper_to_body(x[i]), rp.paper_to_body(x[i + 1])
    p = rp.torpedo_533()
    Mw, Ma = rp.mass_matrix(p, 1.0), rp.mass_matrix(p, 0.0)
    ratio = after[2] / before[2]
    ref_ratio = rp.paper_to_body(ref.x[i + 1])[2] / rp.paper_to_body(ref.x[i])[2]
    print(f"  omega+/omega- = {ratio:.8f} (ref {ref_ratio:.8f}), v+ - v- = {x[i+1,0]-x[i,0]:.6f}")
    assert ratio == pytest.approx(ref_ratio, rel=1e-5)
    assert x[i + 1, 0] - x[i, 0] == pytest.approx(ref.x[i + 1, 0] - ref.x[i, 0], abs=1e-5)
    if kappa == 1.0:
        # generalised momentum kept: M_air nu+ = M_water nu-
        np.testing.assert_allclose(Ma @ after[:3], Mw @ before[:3], rtol=1e-6, atol=1e-3)
        assert ratio > 1.5
        assert x[i + 1, 0] - x[i, 0] > 1.0
    else:
        np.testing.assert_allclose(after[:3], before[:3], rtol=1e-6, atol=1e-6)
    sig = np.asarray(tr.sigma, dtype=float)
    assert sig[i] == 1.0 and sig[i + 1] == 0.0, (sig[i - 2:i + 3], x[i - 2:i + 3, 4])
    bad = np.flatnonzero(sig != ref.sigma)
    assert bad.size == 0, (f"sigma column wrong at t = {t_eval[bad]} (x0 = {x[bad, 4]}): "
                           f"{sig[bad]} vs {ref.sigma[bad]}")
    np.testing.assert_array_equal(np.asarray(tr.regime), np.where(ref.sigma >= 1, 0, 2))


def test_switch_kappa0_close_to_smooth_exit(hsuv):
    """With kappa = 0 the switch agrees with the smooth model to ~1 %."""
    veh, env = torpedo(hsuv)
    out = []
    for exit_model in ("wetted_length", "switch"):
        model = hsuv.Model(veh, env, exit_model=exit_model)
        tr = hsuv.simulate(model, X0, T_END, elevator=DELTA, integrator="dopri5", rtol=1e-10,
                           atol=1e-10, t_eval=T_EVAL)
        out.append(np.asarray(tr.v)[-1])
    assert out[1] == pytest.approx(out[0], rel=0.01)


# ---------------------------------------------------------------------------------------------
# elevator forms
# ---------------------------------------------------------------------------------------------
def _run(hsuv, elevator, integrator="dopri5", t_eval=T_EVAL, **options):
    veh, env = torpedo(hsuv)
    model = hsuv.Model(veh, env)
    return hsuv.simulate(model, X0, T_END, elevator=elevator, integrator=integrator,
                         rtol=1e-10, atol=1e-10, dt=1e-3, t_eval=t_eval, **options)


# A time-varying elevator: hsuv by default samples it once per integrator step and holds it
# (docs/integrators.md); with DOPRI5's long steps (~0.08 s here) that is an O(step) error that
# rtol does not control, so the elevator has to be evaluated in the right-hand side. Both
# the default and hsuv's continuous_control=True are checked against the exact reference.
ELEVATOR_MODES = [pytest.param({}, id="default"),
                  pytest.param({"continuous_control": True}, id="continuous_control")]


@pytest.mark.parametrize("integrator", ["dopri5", "rk4"])
def test_elevator_constant_table_callable_agree(hsuv, integrator):
    runs = {
        "constant": _run(hsuv, DELTA, integrator),
        "table": _run(hsuv, np.array([[0.0, DELTA], [T_END, DELTA]]), integrator),
        "callable": _run(hsuv, lambda t, x: DELTA, integrator),
    }
    base = states_of(runs["constant"])
    for name, tr in runs.items():
        d = np.abs(states_of(tr) - base).max()
        assert d < 1e-9, f"{name} vs constant: {d:.3e}"
        np.testing.assert_allclose(np.asarray(tr.delta_e, dtype=float), DELTA, atol=1e-15)


@pytest.mark.parametrize("options", ELEVATOR_MODES)
def test_elevator_time_function_table_equals_callable(hsuv, options):
    fun = lambda t, x: 0.01 + 0.01 * t  # noqa: E731
    tab = np.array([[0.0, 0.01], [T_END, 0.01 + 0.01 * T_END]])
    a, b = _run(hsuv, fun, **options), _run(hsuv, tab, **options)
    d = np.abs(states_of(a) - states_of(b)).max()
    assert d < 1e-8, f"table vs callable {d:.3e}"
    ref = reference(elevator=fun, key="ramp")
    worst, per = max_state_diff(a, ref)
    assert worst < STATE_TOL_DOPRI5, f"{worst:.3e} {per}"
    np.testing.assert_allclose(np.asarray(a.delta_e, dtype=float), 0.01 + 0.01 * T_EVAL,
                               rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("options", ELEVATOR_MODES)
def test_elevator_table_with_kink(hsuv, options):
    tab = np.array([[0.0, 0.0], [0.5, 0.04], [1.5, -0.02], [2.0, -0.02]])
    tr = _run(hsuv, tab, **options)
    ref = reference(elevator=tab, key="kinked table")
    worst, per = max_state_diff(tr, ref)
    assert worst < 10 * STATE_TOL_DOPRI5, f"{worst:.3e} {per}"
    np.testing.assert_allclose(np.asarray(tr.delta_e, dtype=float),
                               np.interp(T_EVAL, tab[:, 0], tab[:, 1]), atol=1e-14)


@pytest.mark.parametrize("options", ELEVATOR_MODES)
def test_elevator_callable_receives_public_state(hsuv, options):
    """A (stabilising, unsaturated: |delta_e| < 0.03) state feedback: only right if the callable
    gets x = [v, alpha, omega, theta, x0, y0]."""
    seen = []

    def fb(t, x):
        x = np.asarray(x, dtype=float)
        seen.append(x.shape)
        return DELTA + 0.3 * (x[3] - 0.05) + 0.1 * x[2] + 0.001 * (x[0] - 20.0)

    tr = _run(hsuv, fb, **options)
    assert seen and all(s == (6,) for s in seen)
    ref = reference(elevator=fb, key="feedback")
    assert np.abs(ref.delta_e).max() < 0.03  # far from delta_max: no saturation involved
    worst, per = max_state_diff(tr, ref)
    print(f"\ncallable feedback: max |x - x_ref| = {worst:.3e}")
    assert worst < STATE_TOL_DOPRI5, f"{worst:.3e} {per}"
    x = states_of(tr)
    np.testing.assert_allclose(np.asarray(tr.delta_e, dtype=float),
                               [fb(t, xi) for t, xi in zip(T_EVAL, x)], rtol=1e-12, atol=1e-14)


# ---------------------------------------------------------------------------------------------
# trajectory object
# ---------------------------------------------------------------------------------------------
def test_trajectory_access(hsuv):
    tr = _run(hsuv, DELTA)
    for name in ("t",) + COLUMNS + ("delta_e", "sigma", "regime"):
        a, b = np.asarray(getattr(tr, name)), np.asarray(tr[name])
        assert a.shape == (len(T_EVAL),), name
        np.testing.assert_array_equal(a, b)
    assert isinstance(tr.message, str)
    df = tr.to_pandas()
    for name in ("t",) + COLUMNS + ("delta_e", "sigma", "regime"):
        assert name in df.columns, name
        np.testing.assert_array_equal(df[name].to_numpy(), np.asarray(tr[name]))
    assert len(df) == len(T_EVAL)


def test_t_eval_subset(hsuv):
    t_eval = np.array([0.0, 0.1234567, 0.8, 0.85, 0.9, 2.999, 3.0])
    tr = _run(hsuv, DELTA, t_eval=t_eval)
    assert np.array_equal(np.asarray(tr.t), t_eval)
    ref = reference(t_eval=t_eval)
    worst, _ = max_state_diff(tr, ref)
    assert worst < STATE_TOL_DOPRI5, f"{worst:.3e}"
    np.testing.assert_array_equal(states_of(tr)[0], X0)


# ---------------------------------------------------------------------------------------------
# other vehicles and conservation through hsuv
# ---------------------------------------------------------------------------------------------
def test_nps_auv2_open_loop_steady_run(hsuv):
    """NPS AUV II, neutrally buoyant, horizontal (theta = -pi/2: the body y axis points up, so the
    preset's yc < 0 puts the CG below the CB), thrust = drag at 25 m/s, pitch rate kick 0.05 rad/s.
    Pitch-stable open loop: omega and alpha decay; v stays at 25 m/s."""
    veh = hsuv.presets.nps_auv2()
    env = hsuv.presets.nps_auv2_environment()
    v0 = 25.0
    veh.thrust = hsuv.Thrust.constant(0.5 * env.rho_water * v0 ** 2 * veh.S * veh.Cx)
    model = hsuv.Model(veh, env)
    x0 = [v0, 0.0, 0.05, -math.pi / 2, -200.0, 0.0]
    t_eval = np.linspace(0.0, 5.0, 251)
    tr = hsuv.simulate(model, x0, 5.0, elevator=0.0, integrator="dopri5", rtol=1e-10,
                       atol=1e-10, t_eval=t_eval)
    p, e = rp.params_from_object(veh), rp.env_from_object(env)
    ref = rp.simulate(p, e, x0, 5.0, 0.0, t_eval=t_eval)
    worst, per = max_state_diff(tr, ref)
    print(f"\nnps_auv2 steady: max |x - x_ref| = {worst:.3e}")
    assert worst < STATE_TOL_DOPRI5, f"{worst:.3e} {per}"
    assert len(tr.events) == 0
    assert np.all(np.asarray(tr.sigma) == 1.0)
    assert abs(tr.omega[-1]) < 1e-4 and abs(tr.alpha[-1]) < 1e-4
    assert tr.v[-1] == pytest.approx(v0, abs=0.05)
    # the short-period mode decays: after 1 s omega is down by well over an order of magnitude
    assert abs(np.asarray(tr.omega)[50]) < 0.05 * 0.05


def test_energy_conserved_for_kappa_half_through_hsuv(hsuv):
    veh = hsuv.presets.torpedo_533()
    veh.thrust = hsuv.Thrust.constant(0.0)
    try:
        env = hsuv.Environment(rho_water=1e-9, rho_air=1e-12, g=1e-9)
    except ValueError as exc:  # pragma: no cover - depends on the accepted ranges
        pytest.skip(f"near-vacuum environment rejected: {exc}")
    p = rp.params_from_object(veh)
    t_eval = np.linspace(0.0, 1.0, 101)
    change = {}
    for kappa in (0.0, 0.5, 1.0):
        model = hsuv.Model(veh, env, kappa=kappa)
        tr = hsuv.simulate(model, [20, 0.05, 0.1, 0.05, -5, 0], 1.0, elevator=0.0,
                           integrator="dopri5", rtol=1e-11, atol=1e-11, t_eval=t_eval)
        x = states_of(tr)
        E = np.array([rp.energy(rp.paper_to_body(xi), p, s) for xi, s in zip(x, tr.sigma)])
        change[kappa] = E[-1] / E[0] - 1.0
    print(f"\nrelative energy change through the exit: {change}")
    assert abs(change[0.5]) < 1e-7, change
    assert change[0.0] < -0.01 and change[1.0] > 0.01, change


# ---------------------------------------------------------------------------------------------
# bad inputs
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("x0,kwargs", [
    (X0[:5], {}),
    (X0 + [0.0], {}),
    ([20.0, float("nan"), 0.0, 0.05, -20.0, 0.0], {}),
    (X0, dict(t_end=0.0)),
    (X0, dict(t_end=-1.0)),
    (X0, dict(t_end=float("inf"))),
    (X0, dict(t_end=float("nan"))),
    (X0, dict(dt=0.0)),
    (X0, dict(dt=-1e-3)),
    (X0, dict(integrator="euler")),
    (X0, dict(integrator="dopri5", t_eval=[0.0, 0.5, 0.4])),
    (X0, dict(integrator="dopri5", t_eval=[-0.1, 0.5])),
    (X0, dict(integrator="dopri5", t_eval=[0.0, 3.5])),
    (X0, dict(elevator="up")),
    (X0, dict(elevator=float("nan"))),
    (X0, dict(elevator=[[0.0, 0.0], [0.0, 1.0]])),          # table times not increasing
    (X0, dict(elevator=lambda t, x: float("nan"))),         # a callable that returns NaN
])
def test_simulate_bad_inputs(hsuv, x0, kwargs):
    veh, env = torpedo(hsuv)
    model = hsuv.Model(veh, env)
    kw = dict(t_end=1.0, elevator=DELTA, integrator="rk4", dt=1e-3)
    kw.update(kwargs)
    t_end = kw.pop("t_end")
    with pytest.raises(ValueError):
        hsuv.simulate(model, x0, t_end, **kw)


# --- closed forms (mirrors tests/cpp/test_simulator.cpp) -------------------------------------
def _surge(p, env, v0, x00):
    """Vertical pure surge: v' = a - b v^2 (eq. (1) with theta = alpha = omega = 0)."""
    M = p["m"] + p["lambda11"]
    dG = p["m"] * env["g"] - env["rho_water"] * env["g"] * p["V"]
    a, b = (p["thrust"] - dG) / M, 0.5 * env["rho_water"] * p["S"] * p["Cx"] / M
    w, rab = np.sqrt(a / b), np.sqrt(a * b)
    c = np.arctanh(v0 / w)
    v = lambda t: w * np.tanh(rab * t + c)  # noqa: E731
    x = lambda t: x00 + np.log(np.cosh(rab * t + c) / np.cosh(c)) / b  # noqa: E731
    t_at = lambda h: (np.arccosh(np.cosh(c) * np.exp(b * (h - x00))) - c) / rab  # noqa: E731
    return v, x, t_at


@pytest.mark.parametrize("integrator", ["rk4", "dopri5"])
def test_surge_only_motion_matches_closed_form(hsuv, integrator):
    p, env = rp.torpedo_533(), rp.torpedo_533_environment()
    v, x, _ = _surge(p, env, 20.0, -150.0)
    tr = hsuv.simulate(hsuv.Model(), [20.0, 0, 0, 0, -150.0, 0], 3.0, integrator=integrator, rtol=1e-11, atol=1e-11)
    assert tr.ok, tr.message
    assert np.abs(tr.v - v(tr.t)).max() < 1e-9
    assert np.abs(tr.x0 - x(tr.t)).max() < 1e-8
    assert np.all(tr.alpha == 0.0) and np.all(tr.omega == 0.0)


@pytest.mark.parametrize("integrator", ["rk4", "dopri5"])
def test_nose_event_located_to_closed_form_time(hsuv, integrator):
    p, env = rp.torpedo_533(), rp.torpedo_533_environment()
    _, _, t_at = _surge(p, env, 20.0, -10.0)
    tr = hsuv.simulate(hsuv.Model(), [20.0, 0, 0, 0, -10.0, 0], 0.5, integrator=integrator, rtol=1e-11, atol=1e-11)
    ev = tr.event("nose_reaches_surface")
    assert ev is not None and abs(ev.t - t_at(-p["L"] / 2)) < 1e-9


def test_runs_that_cannot_finish_are_refused_or_stopped(hsuv):
    model = hsuv.Model()
    with pytest.raises(ValueError, match="max_steps"):
        hsuv.simulate(model, X0, 1e6, dt=1e-3)          # 1e9 steps: refused before it starts
    tr = hsuv.simulate(model, X0, 1.0, dt=1e-3, max_log_rows=100)
    assert tr.status == "stopped_by_system" and "max_log_rows" in tr.message
