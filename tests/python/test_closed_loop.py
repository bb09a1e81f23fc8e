"""Closed-loop behaviour (docs/controllers.md, docs/scenarios.md) against independent references:
scipy.signal.lsim for the reference model, scalar ODEs solved with scipy for the sliding
variable, the Lyapunov identity, measured chattering, actuator plumbing and the paper's
`exit-water-model` finding.

Test names match the C++ suite (tests/cpp/test_closed_loop.cpp) where both exist.
Measured numbers are quoted in the docstrings (hsuv 0.1.0, this machine).
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import cumulative_simpson, solve_ivp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import controller_reference as R  # noqa: E402
import hsuv  # noqa: E402

P, ENV = R.torpedo_533(), R.environment()
DEEP = [20.0, 0.0, 0.0, 0.0, -500.0, 0.0]  # nose up, CB 500 m deep: no crossing within 10 s


def paper_model(**kw):
    return hsuv.Model(density="paper", **kw)


# ------------------------------------------------------------------------------------------------
# 1. Reference model (eq. 5 corrected) vs scipy.signal.lsim
# ------------------------------------------------------------------------------------------------
T_REF = 8.0
TE_REF = np.linspace(0.0, T_REF, 8001)
A5 = math.radians(5.0)


def _quintic(u):
    return u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u)


REF_CASES = {
    # name: (command, theta_c(t) written independently, lsim interpolation, integrator, tolerance)
    "sine": (lambda: hsuv.command("sine", 5.0, 0.1), lambda t: A5 * np.sin(2 * np.pi * 0.1 * t), True, "rk4", 5e-8),
    "step_at_0": (lambda: hsuv.command("step", 5.0), lambda t: np.full_like(t, A5), False, "rk4", 1e-12),
    # a step inside the run: DOPRI5 (its error control finds the jump); lsim with zero-order hold is exact
    "step_at_1": (lambda: hsuv.command("step", 5.0, t0=1.0), lambda t: np.where(t >= 1.0, A5, 0.0), False, "dopri5", 1e-8),
    "smooth_step": (lambda: hsuv.command("smooth_step", 5.0, t0=1.0, duration=2.0),
                    lambda t: A5 * _quintic(np.clip((t - 1.0) / 2.0, 0.0, 1.0)), True, "rk4", 5e-8),
    # piecewise linear: lsim's linear interpolation is exact on a grid holding the breakpoints
    "table": (lambda: hsuv.command("table", times=[0, 2, 3.5, 6], values_deg=[0, 4, -3, 1]),
              lambda t: np.radians(np.interp(t, [0, 2, 3.5, 6], [0, 4, -3, 1])), True, "rk4", 1e-11),
}


@pytest.mark.parametrize("case", list(REF_CASES))
def test_reference_model_matches_lsim(case):
    """Logged z1r, z2r = lsim of k1/(s^2 + k2 s + k1) driven by theta_c, z(0) = (theta0, omega0).
    Measured: sine/smooth_step 5e-9 rad (lsim's own interpolation error), step 1e-14, step at
    1 s (DOPRI5) 5e-10, table 6e-14."""
    make_cmd, theta_c, interp, integrator, tol = REF_CASES[case]
    model = paper_model()
    x0 = [20.0, 0.0, 0.02, 0.05, -500.0, 0.0]  # theta0 = 0.05, omega0 = 0.02: z(0) = (0.05, 0.02)
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model), x0, T_REF, command=make_cmd(),
                                   integrator=integrator, rtol=1e-11, atol=1e-13, t_eval=TE_REF)
    assert tr.ok, tr.message
    u = theta_c(TE_REF)
    np.testing.assert_allclose(tr.theta_c, u, rtol=0, atol=1e-15)
    sysr = signal.StateSpace(*R.reference_state_space(1.0, 0.3))
    _, y, _ = signal.lsim(sysr, u, TE_REF, X0=[0.05, 0.02], interp=interp)
    assert np.max(np.abs(tr.z1r - y[:, 0])) < tol
    assert np.max(np.abs(tr.z2r - y[:, 1])) < tol
    assert tr.z1r[0] == 0.05 and tr.z2r[0] == 0.02
    # not vacuous: the reference moved
    assert np.ptp(tr.z1r) > 0.03


def test_reference_model_unity_dc_gain():
    """Step 5 deg, wn = 2 rad/s, zeta = 0.7: z1r(8 s) = 5 deg (residual e^-11 ~ 2e-5 relative
    bound; measured 1e-6), matching the analytic step response."""
    model = paper_model()
    ref = hsuv.reference_model(wn=2.0, zeta=0.7)
    t = np.linspace(0, 8, 81)
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model), DEEP, 8.0, reference=ref,
                                   command=hsuv.command("step", 5.0), t_eval=t)
    assert abs(tr.z1r[-1] / A5 - 1.0) < 2e-5
    np.testing.assert_allclose(tr.z1r, R.reference_step_analytic(t, 4.0, 2.8, A5, 0.0, 0.0), rtol=0, atol=1e-12)
    # the paper's (k1, k2) = (1, 0.3): the analytic response, 62 % overshoot at t = pi/wd
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model), DEEP, 8.0,
                                   command=hsuv.command("step", 5.0), t_eval=t)
    np.testing.assert_allclose(tr.z1r, R.reference_step_analytic(t, 1.0, 0.3, A5, 0.0, 0.0), rtol=0, atol=1e-12)
    overshoot = math.exp(-0.15 * math.pi / math.sqrt(1 - 0.15 ** 2))  # 62 %
    t_peak = math.pi / math.sqrt(1 - 0.15 ** 2)
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model), DEEP, 4.0,
                                   command=hsuv.command("step", 5.0), t_eval=[t_peak])
    assert tr.z1r[0] / A5 == pytest.approx(1.0 + overshoot, rel=1e-11)


# ------------------------------------------------------------------------------------------------
# 3. Exact model: s_dot = -k s - q_s l(s) + Delta(t), e1_dot = -c e1 + s
# ------------------------------------------------------------------------------------------------
def test_smc_sliding_variable_obeys_reaching_law():
    """Plant == controller model (paper density, water model, 500 m deep, continuous control,
    DOPRI5 rtol 1e-11). zr(0) = (theta(0), omega(0)) makes e(0) = 0, so an initial error is
    created by a smooth pitch-acceleration pulse Delta(t) = 2 sin^2(pi t/0.3) on [0, 0.3] s
    (plant only). Then s_dot = -k s - q_s l(s) + Delta(t) exactly, and after the pulse the pure
    reaching law. Measured: max |s - s_ode| = 1.4e-12 (max |s| = 0.149), e1 9e-14."""
    model = paper_model()
    c, k, q_s, delta = 5.0, 8.0, 0.01, 0.05
    A, T = 2.0, 0.3

    def bump(t):
        return A * math.sin(math.pi * t / T) ** 2 if t < T else 0.0

    te = np.linspace(0.0, 3.0, 301)
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model, c=c, k=k, q_s=q_s, delta=delta),
                                   DEEP, 3.0, perturbation=hsuv.perturbation(delta_f3=bump),
                                   command=hsuv.command("sine", 5.0, 0.1), integrator="dopri5",
                                   rtol=1e-11, atol=1e-13, t_eval=te, continuous_control=True)
    assert tr.ok, tr.message

    def f(t, y):
        s, e1 = y
        return [-k * s - q_s * s / (abs(s) + delta) + bump(t), -c * e1 + s]

    sol = solve_ivp(f, (0.0, 3.0), [0.0, 0.0], t_eval=te, method="DOP853", rtol=1e-12, atol=1e-15, max_step=0.01)
    assert np.max(np.abs(tr.s)) > 0.1
    np.testing.assert_allclose(tr.s, sol.y[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr.e1, sol.y[1], rtol=0, atol=1e-10)
    np.testing.assert_allclose(tr.s, 5.0 * tr.e1 + tr.e2, rtol=0, atol=1e-15)


def test_fl_error_obeys_linear_dynamics():
    """Feedback linearisation, exact model: e1'' + kd e1' + kp e1 = Delta(t)."""
    model = paper_model()
    kp, kd = 40.0, 13.0
    A, T = 2.0, 0.3

    def bump(t):
        return A * math.sin(math.pi * t / T) ** 2 if t < T else 0.0

    te = np.linspace(0.0, 2.0, 201)
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.feedback_linearization(model, kp=kp, kd=kd), DEEP, 2.0,
                                   perturbation=hsuv.perturbation(delta_f3=bump), integrator="dopri5",
                                   rtol=1e-11, atol=1e-13, t_eval=te, continuous_control=True)
    sol = solve_ivp(lambda t, y: [y[1], -kp * y[0] - kd * y[1] + bump(t)], (0, 2), [0, 0], t_eval=te,
                    method="DOP853", rtol=1e-12, atol=1e-15, max_step=0.01)
    assert np.max(np.abs(tr.e1)) > 5e-3
    np.testing.assert_allclose(tr.e1, sol.y[0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(tr.e2, sol.y[1], rtol=0, atol=1e-9)


# ------------------------------------------------------------------------------------------------
# 4. Adaptive law: Lyapunov function and parameter convergence
# ------------------------------------------------------------------------------------------------
SCALE = np.array([6.0, 45.0, 6.0, 1.0, 1.0])
PHI_TRUE = np.array([0.5, -0.4, 0.3, 0.8, 1.5])


def _adaptive_run(regressor, phi, t_end, amplitude=5.0, frequency=0.1, t_eval=None):
    """True plant: omega_dot += sum_j dk_j d_j with dk = phi / scale (vector) or phi w / scale
    (scalar): exactly the controller's structure phi^T dbar (r = 1 submerged)."""
    model = paper_model()
    dk = phi / SCALE if regressor == "vector" else phi[0] / SCALE
    ctl = hsuv.controllers.adaptive_backstepping(model, regressor=regressor, phi_reference=phi)
    x0 = [20.0, 0.0, 0.0, 0.0, -5000.0, 0.0]
    return hsuv.simulate_closed_loop(model, ctl, x0, t_end, perturbation=hsuv.perturbation(delta_k3=dk),
                                     command=hsuv.command("sine", amplitude, frequency), integrator="dopri5",
                                     rtol=1e-10, atol=1e-12, continuous_control=True, t_eval=t_eval)


@pytest.mark.parametrize("regressor", ["vector", "scalar"])
def test_adaptive_lyapunov_non_increasing(regressor):
    """V = e1^2/2 + s^2/2 + |phi - phihat|^2/(2 gamma) never increases (constant true phi, exact
    structure). Measured: max increase -1e-9 (vector: V strictly decreasing), +5e-33 (scalar,
    at round-off once converged). Also V(t) - V(0) = -int (c e1^2 + k s^2 + q_s s l(s)) dt
    (Simpson on a 1 ms grid; measured residual 7e-10 V(0))."""
    phi = PHI_TRUE if regressor == "vector" else np.array([0.7])
    te = np.linspace(0.0, 10.0, 10001)
    tr = _adaptive_run(regressor, phi, 10.0, t_eval=te)
    assert tr.ok, tr.message
    V = tr.lyapunov
    assert V[0] == pytest.approx(float(phi @ phi) / 40.0, rel=1e-14)  # e(0) = 0, phihat(0) = 0
    assert np.max(np.diff(V)) <= 1e-9 * V[0]
    assert V[-1] < 0.9 * V[0]
    cols = [c for c in tr.columns if c.startswith("phihat")]
    phihat = np.column_stack([tr[c] for c in cols])
    V_ref = 0.5 * tr.e1 ** 2 + 0.5 * tr.s ** 2 + 0.5 * np.sum((phi - phihat) ** 2, axis=1) / 20.0
    np.testing.assert_allclose(V, V_ref, rtol=1e-12, atol=1e-18)
    Vdot = -(5.0 * tr.e1 ** 2 + 8.0 * tr.s ** 2 + 0.01 * tr.s * tr.s / (np.abs(tr.s) + 0.05))
    integral = cumulative_simpson(Vdot, x=te, initial=0.0)
    assert np.max(np.abs(V - V[0] - integral)) < 1e-8 * V[0]
    # the elevator is never near saturation (otherwise the fade would change V_dot)
    assert np.max(np.abs(tr.delta_e_cmd)) < math.radians(20)


def test_adaptive_scalar_estimate_converges():
    """Scalar regressor, constant phi = 0.7, 5 deg 0.1 Hz sine, 10 s, 5 km deep: the estimate
    converges (measured |phihat - 0.7| < 1e-9 at 10 s) and |e1| after 5 s < 1e-6 deg."""
    tr = _adaptive_run("scalar", np.array([0.7]), 10.0)
    assert tr.ok
    assert abs(tr["phihat"][-1] - 0.7) < 1e-6
    assert np.degrees(np.max(np.abs(tr.e1[tr.t > 5.0]))) < 1e-6


def test_adaptive_vector_estimate_matches_disturbance():
    """5-vector regressor: d1 = v w cos(alpha) and d3 = -v w are almost collinear, so phi itself
    is not identifiable here (phihat converges to phi only under persistent
    excitation; phihat_1 = -phihat_3 throughout, measured phihat(60 s) = (0.18, -0.05, -0.18,
    0.90, 1.44) for phi = (0.5, -0.4, 0.3, 0.8, 1.5)). What converges is the estimated
    disturbance along the trajectory: |(phihat - phi)^T dbar(x)| over 10 s windows falls from
    1.5 to 1.0e-3 (20 deg 0.2 Hz sine, 60 s, 5 km deep, gamma 20)."""
    tr = _adaptive_run("vector", PHI_TRUE, 60.0, amplitude=20.0, frequency=0.2,
                       t_eval=np.linspace(0.0, 60.0, 6001))
    assert tr.ok
    X = np.column_stack([tr.v, tr.alpha, tr.omega, tr.theta, tr.x0, tr.y0])
    phihat = np.column_stack([tr[f"phihat_{j}"] for j in range(5)])
    dbar = np.array([R.regressor(x) / SCALE for x in X])
    err = np.abs(np.sum((phihat - PHI_TRUE) * dbar, axis=1))
    first, last = err[tr.t <= 10.0].max(), err[tr.t > 50.0].max()
    assert first > 1.0
    assert last < 5e-3
    assert np.max(np.abs(tr.e1[tr.t > 50.0])) < math.radians(0.01)


# ------------------------------------------------------------------------------------------------
# 5. Chattering: boundary layer vs sign(s)
# ------------------------------------------------------------------------------------------------
def test_boundary_layer_reduces_chattering():
    """RK4, dt 1 ms, 5 s, q_s = 0.5 > |Delta| so the ideal law slides on s = 0, plant-only
    Delta(t) = 0.3 sin(2t). Total variation of delta_e: sign 73.8 rad, boundary layer 0.046 rad:
    factor 1609 (asserted > 200). With the paper's q_s = 0.01 the factor is only 1.2 (the
    switching term is tiny). The price of the layer: |s| 2e-2 instead of 8e-4."""
    model = paper_model()
    pert = hsuv.perturbation(delta_f3=lambda t: 0.3 * math.sin(2.0 * t))
    tv, s_late = {}, {}
    for sw in ("sign", "boundary_layer"):
        tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model, q_s=0.5, switching=sw), DEEP,
                                       5.0, perturbation=pert, integrator="rk4", dt=1e-3)
        assert tr.ok
        tv[sw] = np.sum(np.abs(np.diff(tr.delta_e)))
        s_late[sw] = np.max(np.abs(tr.s[tr.t > 1.0]))
    assert tv["sign"] > 200.0 * tv["boundary_layer"], tv
    assert s_late["sign"] < s_late["boundary_layer"]


# ------------------------------------------------------------------------------------------------
# 6. Plumbing: sampling, saturation, rate limit, lag, Python controllers, plant-only perturbations
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("integrator", ["rk4", "dopri5"])
def test_control_period_holds_elevator(integrator):
    """control_period = 10 ms: delta_e is constant on [k T, (k+1) T) and changes at samples."""
    model = paper_model()
    pert = hsuv.perturbation(delta_f3=lambda t: 0.5 * math.sin(3.0 * t))
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model), DEEP, 1.0, perturbation=pert,
                                   integrator=integrator, dt=1e-3, control_period=0.01)
    assert tr.ok
    k = np.floor(tr.t / 0.01 + 1e-7).astype(int)
    for kk in np.unique(k):
        assert np.ptp(tr.delta_e[k == kk]) == 0.0
    # every sample instant is a row (DOPRI5 lands on them) and the held value changes ~ every sample
    assert np.sum(np.abs(tr.t / 0.01 - np.round(tr.t / 0.01)) < 1e-9) == 101
    assert len(np.unique(tr.delta_e)) > 95


def test_actuator_saturation():
    """A fast reference (wn 5) and a 40 deg step: delta_e_cmd exceeds 30 deg, delta_e never does."""
    model = paper_model()
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model), DEEP, 2.0,
                                   reference=hsuv.reference_model(wn=5.0, zeta=0.7), command=hsuv.command("step", 40.0))
    dmax = math.radians(30.0)
    assert np.max(np.abs(tr.delta_e_cmd)) > 1.2 * dmax
    assert np.max(np.abs(tr.delta_e)) <= dmax * (1 + 1e-15)
    assert np.max(np.abs(tr.delta_e)) == pytest.approx(dmax, rel=1e-15)


@pytest.mark.parametrize("period", [0.0, 0.01])
def test_actuator_rate_limit(period):
    """delta_rate_max = 0.5 rad/s (no lag): |d delta_e| <= rate * (time between samples)."""
    v = hsuv.presets.torpedo_533()
    v.delta_rate_max = 0.5
    model = paper_model(vehicle=v)
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model), DEEP, 2.0,
                                   reference=hsuv.reference_model(wn=5.0, zeta=0.7), command=hsuv.command("step", 20.0),
                                   dt=1e-3, control_period=period)
    assert tr.ok
    step = period if period > 0 else 1e-3
    jumps = np.abs(np.diff(tr.delta_e))
    assert np.max(jumps) <= 0.5 * step * (1 + 1e-9)
    assert np.max(jumps) == pytest.approx(0.5 * step, rel=1e-6)  # the limit was active
    assert np.max(np.abs(tr.delta_e_cmd - tr.delta_e)) > 0.05


class StepController:
    """A Python controller: delta_cmd = 0.1 rad from t = T_STEP on."""
    T_STEP = 0.5005
    name = "step"

    def evaluate(self, inp, xc):
        return 0.1 if inp.t >= self.T_STEP else 0.0


def test_actuator_lag_step_response():
    """actuator_tau = 50 ms: delta_e = 0.1 (1 - exp(-(t - t_s)/tau)) after the first sample t_s
    at which the command is 0.1 (measured error 1e-11 rad with RK4, dt 1 ms)."""
    v = hsuv.presets.torpedo_533()
    v.actuator_tau = 0.05
    model = paper_model(vehicle=v)
    tr = hsuv.simulate_closed_loop(model, StepController(), DEEP, 1.0, integrator="rk4", dt=1e-3)
    assert tr.ok
    t_s = tr.t[np.argmax(tr.t >= StepController.T_STEP)]
    assert t_s == pytest.approx(0.501, abs=1e-9)
    after = tr.t >= t_s
    expected = 0.1 * (1.0 - np.exp(-(tr.t[after] - t_s) / 0.05))
    np.testing.assert_allclose(tr.delta_e[after], expected, rtol=0, atol=1e-9)
    assert np.all(tr.delta_e[~after] == 0.0)
    assert tr.delta_e[-1] == pytest.approx(0.1 * (1 - math.exp(-(1.0 - t_s) / 0.05)), abs=1e-9)


class PySMC:
    """The SMC of eq. (9) written in Python over the library's own f3_g3 (plant-level plumbing
    test: the same law must give the same trajectory through the PythonController path)."""
    name = "py_smc"

    def __init__(self, model, c=5.0, k=8.0, q_s=0.01, delta=0.05):
        self.model, self.c, self.k, self.q_s, self.delta = model, c, k, q_s, delta

    def evaluate(self, inp, xc):
        x = np.array(inp.x)
        f3, g3 = self.model.f3_g3(inp.t, x)  # deep: the state's own immersion is sigma = 1
        e1, e2 = x[3] - inp.z1r, x[2] - inp.z2r
        s = self.c * e1 + e2
        u = (inp.z2r_dot - f3 - self.c * e2 - self.k * s - self.q_s * s / (abs(s) + self.delta)) / g3
        return hsuv.controllers.ControlOutput(u, s, 0.5 * s * s)


def test_python_controller_matches_cpp_smc():
    """Measured: all columns agree to 5e-17."""
    model = paper_model()
    pert = hsuv.perturbation(delta_f3=1.0, delta_g3=2.0)
    a = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model), DEEP, 2.0, perturbation=pert)
    b = hsuv.simulate_closed_loop(model, PySMC(model), DEEP, 2.0, perturbation=pert)
    assert a.columns == b.columns and len(a) == len(b)
    np.testing.assert_allclose(b.data, a.data, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(a.delta_e)) > 0.01


def test_controller_never_sees_perturbation():
    """Plant Cy_alpha +20 % and mz_delta -10 % (relative errors, plant only), nominal controller:
    the trajectory differs from the nominal run, and every logged delta_e_cmd is the SMC law of
    the NOMINAL model (controller_reference with nominal parameters) at the logged state."""
    v = hsuv.presets.torpedo_533()
    v.Cy_alpha *= 1.2
    v.mz_delta *= 0.9
    plant = paper_model(vehicle=v)
    nominal = paper_model()
    ctl = hsuv.controllers.sliding_mode(nominal)
    cmd = hsuv.command("sine", 5.0, 0.2)
    a = hsuv.simulate_closed_loop(plant, ctl, DEEP, 3.0, command=cmd)
    b = hsuv.simulate_closed_loop(nominal, ctl, DEEP, 3.0, command=cmd)
    assert np.max(np.abs(a.e1)) > 100 * max(np.max(np.abs(b.e1)), 1e-12)
    pert = R.torpedo_533()
    pert["Cy_alpha"] *= 1.2
    pert["mz_delta"] *= 0.9
    n_diff = 0
    for i in range(0, len(a), 97):
        x = np.array([a.v[i], a.alpha[i], a.omega[i], a.theta[i], a.x0[i], a.y0[i]])
        z2r_dot = -a.z1r[i] - 0.3 * a.z2r[i] + a.theta_c[i]
        u_nom, _ = R.smc_law(x, a.z1r[i], a.z2r[i], z2r_dot, 5, 8, 0.01, 0.05, p=P, env=ENV, mode="paper")
        u_pert, _ = R.smc_law(x, a.z1r[i], a.z2r[i], z2r_dot, 5, 8, 0.01, 0.05, p=pert, env=ENV, mode="paper")
        assert a.delta_e_cmd[i] == pytest.approx(u_nom, rel=1e-10, abs=1e-14)
        n_diff += abs(u_pert - u_nom) > 1e-3 * abs(u_nom) + 1e-9
    assert n_diff > 10
    # an additive plant perturbation is not seen either
    c = hsuv.simulate_closed_loop(nominal, ctl, DEEP, 3.0, command=cmd, perturbation=hsuv.perturbation(delta_f3=1.0))
    for i in range(0, len(c), 211):
        x = np.array([c.v[i], c.alpha[i], c.omega[i], c.theta[i], c.x0[i], c.y0[i]])
        z2r_dot = -c.z1r[i] - 0.3 * c.z2r[i] + c.theta_c[i]
        u_nom, _ = R.smc_law(x, c.z1r[i], c.z2r[i], z2r_dot, 5, 8, 0.01, 0.05, p=P, env=ENV, mode="paper")
        assert c.delta_e_cmd[i] == pytest.approx(u_nom, rel=1e-10, abs=1e-14)


def test_stall_stops_with_message():
    """Thrust 1 N, nose up: v falls below v_min = 0.5 m/s (measured at t = 5.085 s)."""
    v = hsuv.presets.torpedo_533()
    v.thrust = hsuv.Thrust.constant(1.0)
    model = paper_model(vehicle=v)
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model), DEEP, 20.0)
    assert tr.status == "stopped_by_system"
    assert not tr.ok
    assert "v_min" in tr.message and "stall" in tr.message
    assert np.all(np.isfinite(tr.data))
    assert 4.0 < tr.t[-1] < 6.0
    assert tr.v[-1] < 0.5 and np.all(tr.v[:-1] >= 0.5)


def test_tumbling_stops_with_message():
    """The water-model adaptive SMC in physical density tumbles after exit (its model
    overestimates the elevator's effect in air ~480 times);
    omega_max = 1 rad/s stops it (measured at t = 9.57 s) with the reason in the message."""
    model = hsuv.Model(density="physical")
    ctl = hsuv.controllers.adaptive_backstepping(model, controller_model="water")
    tr = hsuv.simulate_closed_loop(model, ctl, [20, 0, 0, 0, -150, 0], 10.0, omega_max=1.0)
    assert tr.status == "stopped_by_system"
    assert "omega_max" in tr.message and "diverged" in tr.message
    assert np.all(np.isfinite(tr.data))
    assert tr.t[-1] < 10.0


def test_absurd_gains_stay_finite():
    """Absurd reaching gains (k = 1e6) with RK4 at 1 ms: saturation keeps the loop bounded;
    nothing becomes NaN and the run finishes."""
    model = paper_model()
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model, c=1e4, k=1e6), DEEP, 2.0,
                                   perturbation=hsuv.perturbation(delta_f3=1.0))
    assert np.all(np.isfinite(tr.data))
    assert np.max(np.abs(tr.delta_e)) <= math.radians(30.0) * (1 + 1e-15)


def test_bad_closed_loop_inputs_raise():
    model = paper_model()
    ctl = hsuv.controllers.sliding_mode(model)
    sim = hsuv.simulate_closed_loop
    bad = [
        lambda: sim(model, ctl, [20, 0, 0, 0, -500], 1.0),
        lambda: sim(model, ctl, [20, 0, 0, 0, -500, 0, 0], 1.0),
        lambda: sim(model, ctl, [20, 0, 0, float("nan"), -500, 0], 1.0),
        lambda: sim(model, ctl, [0.1, 0, 0, 0, -500, 0], 1.0),
        lambda: sim(model, ctl, DEEP, -1.0),
        lambda: sim(model, ctl, DEEP, 1.0, integrator="euler"),
        lambda: sim(model, ctl, DEEP, 1.0, control_period=-0.01),
        lambda: sim(model, ctl, DEEP, 1.0, control_period=0.01, continuous_control=True),
        lambda: sim(model, ctl, DEEP, 1.0, reference=hsuv.reference_model(k1=-1.0, k2=0.3)),
        lambda: sim(model, ctl, DEEP, 1.0, not_an_option=3),
        lambda: sim(model, object(), DEEP, 1.0),
        lambda: sim("plant", ctl, DEEP, 1.0),
        lambda: hsuv.command("ramp"),
        lambda: hsuv.command("smooth_step", duration=0.0),
        lambda: hsuv.command("table", times=[0, 0], values_deg=[1, 2]),
        lambda: hsuv.command("function", function=3),
    ]
    for i, f in enumerate(bad):
        with pytest.raises(ValueError):
            f()
            pytest.fail(f"case {i} did not raise")


# ------------------------------------------------------------------------------------------------
# LIBRARY BUG (reported, fails until fixed): with continuous_control=True the logged delta_e is
# the elevator of t = 0, not the applied one (cpp/src/simulator.cpp, ClosedLoopSystem: held_ is
# never updated when continuous_control is set; append_row / on_step log held_of(X)).
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("t_eval", [False, True])
def test_continuous_control_logs_applied_elevator(t_eval):
    """Without lag or rate limit the applied elevator is clip(delta_cmd, +-delta_max) at every
    instant: the logged delta_e must equal the logged (clipped) delta_e_cmd. Measured (bug):
    delta_e = 0 throughout while delta_e_cmd reaches 0.024 rad."""
    model = paper_model()
    te = np.linspace(0, 3, 31) if t_eval else None
    tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model), DEEP, 3.0,
                                   perturbation=hsuv.perturbation(delta_f3=1.0), integrator="dopri5",
                                   continuous_control=True, t_eval=te)
    applied = np.clip(tr.delta_e_cmd, -math.radians(30), math.radians(30))
    assert np.max(np.abs(applied)) > 0.01
    np.testing.assert_allclose(tr.delta_e, applied, rtol=1e-12, atol=1e-15)


# ------------------------------------------------------------------------------------------------
# 7. The paper's `exit-water-model` finding (docs/scenarios.md)
# ------------------------------------------------------------------------------------------------
def test_exit_water_model_loses_tracking():
    """Physical density, paper-fig2 start (20 m/s, CB 150 m deep, 5 deg 0.1 Hz), SMC, RK4 1 ms.
    Water controller model: max |e1| after 6 s = 13.8 deg (e1 = -13.8 deg at 10 s).
    Scheduled model: 7e-5 deg after 6 s (7e-4 deg overall)."""
    model = hsuv.Model(density="physical")
    x0 = [20.0, 0.0, 0.0, 0.0, -150.0, 0.0]
    late = {}
    for which in ("water", "scheduled"):
        tr = hsuv.simulate_closed_loop(model, hsuv.controllers.sliding_mode(model, controller_model=which), x0, 10.0)
        assert tr.ok, tr.message
        ev = tr.event("cb_crosses_surface")
        assert ev is not None and 4.8 < ev.t < 5.3
        late[which] = np.degrees(np.max(np.abs(tr.e1[tr.t > 6.0])))
        assert np.max(np.abs(tr.delta_e)) <= math.radians(30) * (1 + 1e-15)
    assert late["water"] > 5.0, late
    assert late["scheduled"] < 0.1, late


# --- Python controllers in the C++ loop: states, errors (the slow path) ---------------------------
def test_python_controller_states_are_integrated():
    import hsuv

    class Clock:
        num_states = 1
        state_names = ["clock"]

        def initial_states(self):
            return [2.0]

        def evaluate(self, inp, xc):
            return 0.0, [1.0]  # xc' = 1: the state is a clock started at 2

    m = hsuv.Model(density="paper")
    tr = hsuv.simulate_closed_loop(m, Clock(), [20.0, 0, 0, 0, -150.0, 0], 1.0, dt=1e-3)
    assert tr.ok, tr.message
    assert abs(tr["clock"][-1] - 3.0) < 1e-12


def test_python_controller_errors_propagate():
    import hsuv

    class Raises:
        def evaluate(self, inp, xc):
            raise RuntimeError("controller failed on purpose")

    class NotFinite:
        def evaluate(self, inp, xc):
            return float("nan")

    class WrongRates:
        num_states = 2

        def evaluate(self, inp, xc):
            return 0.0, [1.0]

    m = hsuv.Model(density="paper")
    x0 = [20.0, 0, 0, 0, -150.0, 0]
    with pytest.raises(RuntimeError, match="on purpose"):
        hsuv.simulate_closed_loop(m, Raises(), x0, 0.1)
    with pytest.raises(ValueError, match="non-finite"):
        hsuv.simulate_closed_loop(m, NotFinite(), x0, 0.1)
    with pytest.raises(ValueError, match="num_states"):
        hsuv.simulate_closed_loop(m, WrongRates(), x0, 0.1)
    with pytest.raises(ValueError, match="evaluate"):
        hsuv.simulate_closed_loop(m, object(), x0, 0.1)
