"""The control laws (docs/controllers.md) at random states, against the independent NumPy
transcription in controller_reference.py (which computes f3, g3 itself from the closed forms with
the nominal parameters; it never calls hsuv).

Test names match the C++ suite (tests/cpp/test_controllers.cpp): SmcLawMatchesSpec <->
test_smc_law_matches_spec, ...
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import controller_reference as R  # noqa: E402
import hsuv  # noqa: E402
from hsuv import _core  # noqa: E402

P, ENV = R.torpedo_533(), R.environment()
RTOL = 1e-11
N_STATES = 40


def random_case(rng, which):
    """A random measured state, reference state and reference acceleration. Deep for 'water'
    and 'air' (the controller's immersion is fixed anyway), near the surface for 'scheduled' so
    that 0 < sigma < 1 occurs."""
    v = rng.uniform(8.0, 45.0)
    alpha = rng.uniform(-0.15, 0.15)
    omega = rng.uniform(-0.6, 0.6)
    theta = rng.uniform(-1.2, 1.2)
    x0 = rng.uniform(-4.0, 4.0) if which == "scheduled" else rng.uniform(-300.0, -10.0)
    x = np.array([v, alpha, omega, theta, x0, rng.uniform(-5, 5)])
    z1r = theta + rng.uniform(-0.05, 0.05)
    z2r = omega + rng.uniform(-0.1, 0.1)
    z2r_dot = rng.uniform(-0.5, 0.5)
    return x, z1r, z2r, z2r_dot


def control_input(model, x, z1r, z2r, z2r_dot, t=0.3, in_air=False):
    return _core.make_control_input(model, t, x, 0.0, z1r, z2r, z2r_dot, in_air)


def close(a, b, rtol=RTOL, atol=1e-13):
    return abs(a - b) <= atol + rtol * abs(b)


MODELS = ["water", "scheduled", "air"]
DENSITIES = ["physical", "paper"]


def test_scheduled_immersion_is_exercised():
    """Guard for the random cases: the scheduled cases do reach 0 < sigma < 1 and sigma = 0, 1."""
    rng = np.random.default_rng(1)
    xs = [random_case(rng, "scheduled")[0] for _ in range(200)]
    sig = [R.wetted(x[4], x[3], P, ENV)[0] for x in xs]
    assert any(0.0 < s < 1.0 for s in sig) and any(s == 0.0 for s in sig) and any(s == 1.0 for s in sig)


@pytest.mark.parametrize("density", DENSITIES)
@pytest.mark.parametrize("which", MODELS)
def test_fl_law_matches_spec(which, density):
    """g3h u = z2r_dot - f3h - kd e2 - kp e1."""
    model = hsuv.Model(density=density)
    rng = np.random.default_rng(10)
    kp, kd = 37.0, 11.5
    ctl = hsuv.controllers.feedback_linearization(model, kp=kp, kd=kd, controller_model=which)
    for _ in range(N_STATES):
        x, z1r, z2r, z2r_dot = random_case(rng, which)
        out, rates = ctl.evaluate(control_input(model, x, z1r, z2r, z2r_dot), np.zeros(0))
        ref = R.fl_law(x, z1r, z2r, z2r_dot, kp, kd, which, P, ENV, density)
        assert close(out.delta_cmd, ref), (x, out.delta_cmd, ref)
        assert rates.size == 0


@pytest.mark.parametrize("switching", ["boundary_layer", "sign", "saturation"])
@pytest.mark.parametrize("density", DENSITIES)
@pytest.mark.parametrize("which", MODELS)
def test_smc_law_matches_spec(which, density, switching):
    """Eq. (9) corrected: g3h u = z2r_dot - f3h - c e2 - k s - q_s l(s), s = c e1 + e2."""
    model = hsuv.Model(density=density)
    rng = np.random.default_rng(20)
    c, k, q_s, delta = 4.0, 7.0, 0.3, 0.04
    ctl = hsuv.controllers.sliding_mode(model, c=c, k=k, q_s=q_s, delta=delta, switching=switching,
                                        controller_model=which)
    for _ in range(N_STATES):
        x, z1r, z2r, z2r_dot = random_case(rng, which)
        out, _ = ctl.evaluate(control_input(model, x, z1r, z2r, z2r_dot), np.zeros(0))
        ref, s = R.smc_law(x, z1r, z2r, z2r_dot, c, k, q_s, delta, switching, which, P, ENV, density)
        assert close(out.delta_cmd, ref), (x, out.delta_cmd, ref)
        assert close(out.s, s)
        assert close(out.lyapunov, 0.5 * s * s)


def test_smc_paper_gains_are_defaults():
    """c 5, k 8, q_s 0.01, delta 0.05, boundary layer (the paper's gains)."""
    model = hsuv.Model(density="paper")
    ctl = hsuv.controllers.sliding_mode(model)
    rng = np.random.default_rng(21)
    for _ in range(10):
        x, z1r, z2r, z2r_dot = random_case(rng, "water")
        out, _ = ctl.evaluate(control_input(model, x, z1r, z2r, z2r_dot), np.zeros(0))
        ref, _ = R.smc_law(x, z1r, z2r, z2r_dot, 5.0, 8.0, 0.01, 0.05, "boundary_layer", "water", P, ENV, "paper")
        assert close(out.delta_cmd, ref)


def test_switching_functions_match_spec():
    for kind in ["sign", "boundary_layer", "saturation"]:
        for s in [-1.0, -0.07, -0.01, 0.0, 1e-9, 0.03, 0.2, 5.0]:
            got = _core.switching_value(hsuv.controllers.SWITCHING[kind], s, 0.05)
            assert got == pytest.approx(R.switching(kind, s, 0.05), rel=1e-15, abs=1e-300)


def test_scheduled_model_in_switch_mode_uses_known_medium():
    """Switch exit model: 'scheduled' inverts the water model until in_air, then the air model,
    whatever x0 says (the medium is the simulator's discrete state)."""
    model = hsuv.Model(exit_model="switch", density="physical")
    ctl = hsuv.controllers.sliding_mode(model, controller_model="scheduled")
    rng = np.random.default_rng(22)
    for _ in range(20):
        x, z1r, z2r, z2r_dot = random_case(rng, "scheduled")
        for in_air, which in [(False, "water"), (True, "air")]:
            # x0 within half a length of the surface (the line-body sigma would be fractional),
            # on the side of the surface that matches the known medium
            x[4] = abs(x[4]) if in_air else -abs(x[4])
            out, _ = ctl.evaluate(control_input(model, x, z1r, z2r, z2r_dot, in_air=in_air), np.zeros(0))
            ref, _ = R.smc_law(x, z1r, z2r, z2r_dot, 5.0, 8.0, 0.01, 0.05, "boundary_layer", which, P, ENV, "physical")
            assert close(out.delta_cmd, ref)


ADAPTIVE_VARIANTS = [
    dict(regressor_kind="vector", backstep=True, density_scaled=True),
    dict(regressor_kind="scalar", backstep=True, density_scaled=True),
    dict(regressor_kind="vector", backstep=False, density_scaled=False),
    dict(regressor_kind="scalar", backstep=False, density_scaled=False),
]


@pytest.mark.parametrize("variant", ADAPTIVE_VARIANTS, ids=lambda v: "-".join(f"{k}={v[k]}" for k in v))
@pytest.mark.parametrize("density", DENSITIES)
@pytest.mark.parametrize("which", MODELS)
def test_adaptive_law_matches_spec(which, density, variant):
    """Eqs. (12)-(13) corrected (docs/controllers.md): the command, s, V and phihat_dot, with the
    regressor dbar = r(sigma_hat) d/scale (vector) or r w.(d/scale) (scalar), r = rho/rho_w."""
    model = hsuv.Model(density=density)
    rng = np.random.default_rng(30)
    c, k, q_s, delta, gamma = 5.0, 8.0, 0.05, 0.05, 17.0
    n = 5 if variant["regressor_kind"] == "vector" else 1
    phi_ref = rng.uniform(-2, 2, n)
    ctl = hsuv.controllers.adaptive_backstepping(
        model, c=c, k=k, q_s=q_s, delta=delta, gamma=gamma, regressor=variant["regressor_kind"],
        backstep=variant["backstep"], density_scaled=variant["density_scaled"], phi_reference=phi_ref,
        controller_model=which, saturation_fade=True)
    assert ctl.num_states == n
    checked_r = set()
    for _ in range(N_STATES):
        x, z1r, z2r, z2r_dot = random_case(rng, which)
        phihat = rng.uniform(-1.0, 1.0, n)
        out, rates = ctl.evaluate(control_input(model, x, z1r, z2r, z2r_dot), phihat)
        u, s, V, rate = R.absmc_law(x, z1r, z2r, z2r_dot, phihat, c, k, q_s, delta, gamma,
                                    regressor_kind=variant["regressor_kind"], backstep=variant["backstep"],
                                    density_scaled=variant["density_scaled"], phi_reference=phi_ref,
                                    which=which, p=P, env=ENV, mode=density)
        assert close(out.delta_cmd, u), (x, out.delta_cmd, u)
        assert close(out.s, s)
        assert close(out.lyapunov, V)
        np.testing.assert_allclose(rates, rate, rtol=1e-10, atol=1e-13)
        checked_r.add(round(R.controller_immersion(which, x, P, ENV)[0], 3))
    if which == "scheduled":
        assert len(checked_r) > 3  # several immersions, not only 0 and 1


def _state_with_command(model, target_u, rng):
    """A deep state whose adaptive command (phihat = 0, water model) is close to target_u: set
    z2r_dot so that the numerator equals target_u g3h."""
    x, z1r, z2r, _ = random_case(rng, "water")
    c, k, q_s, delta = 5.0, 8.0, 0.01, 0.05
    f3, g3 = R.f3_g3(x, 1.0, 0.0, P, ENV, "paper")
    e1, e2 = x[3] - z1r, x[2] - z2r
    s = c * e1 + e2
    rest = -f3 - c * e2 - e1 - k * s - q_s * R.switching("boundary_layer", s, delta)
    z2r_dot = target_u * g3 - rest
    return x, z1r, z2r, z2r_dot


@pytest.mark.parametrize("ratio", [0.5, 0.999, 1.02, 1.05, 1.08, 1.1, 1.3, 3.0])
def test_adaptive_saturation_fade(ratio):
    """mu = clip((1.1 dmax - |u|)/(0.1 dmax), 0, 1) multiplies phihat_dot; off -> mu = 1."""
    model = hsuv.Model(density="paper")
    rng = np.random.default_rng(40 + int(ratio * 100))
    dmax = P["delta_max"]
    for fade in (True, False):
        ctl = hsuv.controllers.adaptive_backstepping(model, saturation_fade=fade)
        for sign in (1.0, -1.0):
            x, z1r, z2r, z2r_dot = _state_with_command(model, sign * ratio * dmax, rng)
            out, rates = ctl.evaluate(control_input(model, x, z1r, z2r, z2r_dot), np.zeros(5))
            assert out.delta_cmd == pytest.approx(sign * ratio * dmax, rel=1e-9)
            u, s, V, rate = R.absmc_law(x, z1r, z2r, z2r_dot, np.zeros(5), 5.0, 8.0, 0.01, 0.05, 20.0,
                                        saturation_fade=fade, which="water", p=P, env=ENV, mode="paper")
            np.testing.assert_allclose(rates, rate, rtol=1e-9, atol=1e-14)
            mu = min(max((1.1 * dmax - abs(u)) / (0.1 * dmax), 0.0), 1.0) if fade else 1.0
            full = 20.0 * R.dbar(x, 1.0, "vector", True, ENV, "paper") * s
            np.testing.assert_allclose(rates, mu * full, rtol=1e-9, atol=1e-14)
            if fade and ratio > 1.1 + 1e-6:
                assert np.all(rates == 0.0)


def test_adaptive_projection():
    """|phihat_j| <= phi_max: a rate pointing outward at the bound is zeroed, inward is kept."""
    model = hsuv.Model(density="paper")
    phi_max = 2.0
    ctl = hsuv.controllers.adaptive_backstepping(model, phi_max=phi_max, saturation_fade=False)
    rng = np.random.default_rng(50)
    n_out = n_in = 0
    for _ in range(30):
        x, z1r, z2r, z2r_dot = random_case(rng, "water")
        phihat = rng.choice([-phi_max, phi_max, 0.3], size=5)
        out, rates = ctl.evaluate(control_input(model, x, z1r, z2r, z2r_dot), phihat)
        s = out.s
        free = 20.0 * R.dbar(x, 1.0, "vector", True, ENV, "paper") * s
        for j in range(5):
            outward = (phihat[j] >= phi_max and free[j] > 0) or (phihat[j] <= -phi_max and free[j] < 0)
            if outward:
                assert rates[j] == 0.0
                n_out += 1
            else:
                assert rates[j] == pytest.approx(free[j], rel=1e-10, abs=1e-15)
                n_in += abs(phihat[j]) >= phi_max
    assert n_out > 5 and n_in > 5


@pytest.mark.parametrize("saturated", [False, True])
def test_pid_law_matches_spec(saturated):
    """u = kp e1 + ki I + kd e2; I_dot = e1 + k_aw (sat(u) - u)/ki (back-calculation)."""
    model = hsuv.Model()
    kp, ki, kd, k_aw, dmax = 2.5, 1.3, 0.4, 7.0, math.radians(25.0)
    ctl = hsuv.controllers.pid(kp=kp, ki=ki, kd=kd, k_aw=k_aw, delta_max=dmax)
    rng = np.random.default_rng(60)
    n_sat = 0
    for _ in range(N_STATES):
        x, z1r, z2r, z2r_dot = random_case(rng, "water")
        I = rng.uniform(0.3, 1.0) * (3.0 if saturated else 0.05) * rng.choice([-1, 1])
        out, rates = ctl.evaluate(control_input(model, x, z1r, z2r, z2r_dot), np.array([I]))
        u, Idot = R.pid_law(x, z1r, z2r, I, kp, ki, kd, k_aw, dmax)
        assert close(out.delta_cmd, u)
        assert rates[0] == pytest.approx(Idot, rel=1e-11, abs=1e-14)
        n_sat += abs(u) > dmax
    if saturated:
        assert n_sat == N_STATES
    # Sign convention: a positive pitch error (nose too high) commands positive elevator (nose down).
    out, _ = ctl.evaluate(control_input(model, np.array([20, 0, 0, 0.1, -100, 0]), 0.0, 0.0, 0.0), np.zeros(1))
    assert out.delta_cmd > 0


def test_model_based_laws_have_g3_sign():
    """At zero error the SMC/FL command to raise the nose (z2r_dot > 0) is negative (g3 < 0)."""
    model = hsuv.Model(density="paper")
    x = np.array([25.0, 0.0, 0.0, 0.0, -100.0, 0.0])
    inp = control_input(model, x, 0.0, 0.0, 0.5)
    for ctl in (hsuv.controllers.sliding_mode(model), hsuv.controllers.feedback_linearization(model),
                hsuv.controllers.adaptive_backstepping(model)):
        out, _ = ctl.evaluate(inp, np.zeros(ctl.num_states))
        assert out.delta_cmd < 0
        # f3 = 0 at this state (theta = 0, omega = 0, alpha = 0, yc = 0): u = z2r_dot / g3
        assert out.delta_cmd == pytest.approx(0.5 / R.f3_g3(x, 1.0, 0.0, P, ENV)[1], rel=1e-12)


def test_reference_model_from_paper():
    """The paper's a1 = -1, a2 = -0.3 read as k1 = 1, k2 = 0.3; wn, zeta -> k1 = wn^2, k2 = 2 zeta wn."""
    r = _core.ReferenceModel.from_paper(-1.0, -0.3)
    assert (r.k1, r.k2) == (1.0, 0.3)
    r = hsuv.reference_model()
    assert (r.k1, r.k2) == (1.0, 0.3)
    r = hsuv.reference_model(wn=2.0, zeta=0.7)
    assert r.k1 == pytest.approx(4.0) and r.k2 == pytest.approx(2.8)
    with pytest.raises(ValueError):
        hsuv.reference_model(wn=2.0)
    with pytest.raises(ValueError):
        hsuv.reference_model(k1=-1.0, k2=0.3)
    with pytest.raises(ValueError):
        hsuv.reference_model(k1=1.0, k2=0.0)


def test_bad_controller_inputs_raise():
    model = hsuv.Model()
    C = hsuv.controllers
    bad = [
        lambda: C.sliding_mode(model, k=-1.0),
        lambda: C.sliding_mode(model, c=0.0),
        lambda: C.sliding_mode(model, c=-5.0),
        lambda: C.sliding_mode(model, q_s=-0.01),
        lambda: C.sliding_mode(model, delta=0.0),
        lambda: C.sliding_mode(model, switching="tanh"),
        lambda: C.sliding_mode(model, controller_model="ocean"),
        lambda: C.sliding_mode("not a model"),
        lambda: C.feedback_linearization(model, kp=-1.0),
        lambda: C.feedback_linearization(model, kd=-1.0),
        lambda: C.feedback_linearization(model, controller_model="Water"),
        lambda: C.adaptive_backstepping(model, gamma=-1.0),
        lambda: C.adaptive_backstepping(model, phi_max=0.0),
        lambda: C.adaptive_backstepping(model, regressor="matrix"),
        lambda: C.adaptive_backstepping(model, scale=(6, 45, 0, 1, 1)),
        lambda: C.adaptive_backstepping(model, scale=(6, 45, 6, 1)),
        lambda: C.adaptive_backstepping(model, k=-8.0),
        lambda: C.pid(kp=-1.0),
        lambda: C.pid(ki=-1.0),
        lambda: C.pid(delta_max=0.0),
        lambda: C.make("mpc", model),
    ]
    for i, f in enumerate(bad):
        with pytest.raises(ValueError):
            f()
            pytest.fail(f"case {i} did not raise")


def test_evaluate_rejects_wrong_state_count():
    model = hsuv.Model()
    inp = control_input(model, np.array([20, 0, 0, 0, -100, 0.0]), 0, 0, 0)
    with pytest.raises(ValueError):
        hsuv.controllers.adaptive_backstepping(model).evaluate(inp, np.zeros(1))
    with pytest.raises(ValueError):
        hsuv.controllers.sliding_mode(model).evaluate(inp, np.zeros(2))
    with pytest.raises(ValueError):
        _core.make_control_input(model, 0.0, np.zeros(5), 0, 0, 0, 0)
