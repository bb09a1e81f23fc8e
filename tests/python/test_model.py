"""hsuv.Model against the independent NumPy reference (tests/python/reference_plant.py).

The reference builds M(sigma) and F of eq. (1) corrected (docs/model.md) and solves them with
np.linalg.solve; the closed forms of the affine form are checked against that solve. Tests named
test_reference_* check the reference itself (they run without hsuv); every other test needs hsuv
and is skipped if it does not import.
"""
import math
import zlib

import numpy as np
import pytest

import reference_plant as rp

PRESETS = ("torpedo_533", "nps_auv2", "remus100")
SIGMA_KINDS = ("water", "crossing", "air")
T_DEFAULT = 0.7
REL_TOL = 1e-9

MEASURED = {}


@pytest.fixture(scope="module")
def hsuv():
    return pytest.importorskip("hsuv")


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------
def vehicle_and_env(hsuv, preset):
    veh = getattr(hsuv.presets, preset)()
    env = getattr(hsuv.presets, preset + "_environment")()
    return veh, env


def rel_err(h, r):
    """max_i |h_i - r_i| / (|r_i| + floor), floor = 1e-10 max(1, max|r|) (guards exact zeros)."""
    h = np.asarray(h, dtype=float)
    r = np.asarray(r, dtype=float)
    floor = 1e-10 * max(1.0, float(np.max(np.abs(r))))
    return float(np.max(np.abs(h - r) / (np.abs(r) + floor)))


def call_k3(model, t, x):
    """k3 per the brief is k3(t, x); hsuv may expose k3(x) (k3 does not depend on t). The
    signature itself is checked by test_k3_signature; the physics tests accept both."""
    try:
        return np.asarray(model.k3(t, x), dtype=float)
    except TypeError:
        return np.asarray(model.k3(x), dtype=float)


def record(key, value):
    MEASURED[key] = max(MEASURED.get(key, 0.0), value)


def random_state(rng, L, x_s, kind, tail_first=False):
    if tail_first:
        th = rng.uniform(math.pi - 1.2, math.pi + 1.2)
    else:
        th = rng.uniform(-1.3, 1.3)
    half = 0.5 * L * abs(math.cos(th))
    if kind == "water":
        x0 = x_s - half - rng.uniform(0.05, 40.0)
    elif kind == "air":
        x0 = x_s + half + rng.uniform(0.05, 40.0)
    else:
        x0 = rp.x_for_sigma(rng.uniform(0.02, 0.98), th, L, x_s)
    return np.array([rng.uniform(2.0, 45.0), rng.uniform(-0.35, 0.35), rng.uniform(-1.5, 1.5),
                     th, x0, rng.uniform(-10.0, 10.0)])


def states(seed, L, x_s, kinds=SIGMA_KINDS, n=12):
    rng = np.random.default_rng(seed)
    out = []
    for kind in kinds:
        for i in range(n):
            out.append((kind, random_state(rng, L, x_s, kind, tail_first=(i % 4 == 3)),
                        rng.uniform(-0.5, 0.5), rng.uniform(0.0, 8.0)))
    return out


# ---------------------------------------------------------------------------------------------
# the reference on its own
# ---------------------------------------------------------------------------------------------
def test_reference_closed_form_matches_numerical_solve():
    p, env = rp.torpedo_533(), rp.torpedo_533_environment()
    worst = 0.0
    for kind, x, de, t in states(1, p["L"], env["x_s"], n=30):
        for density in ("physical", "paper"):
            for kappa in (0.0, 0.5, 1.0):
                d = rp.rhs_paper(t, x, de, p, env, density=density, kappa=kappa)
                f, g = rp.affine(t, x, p, env, density=density, kappa=kappa)
                worst = max(worst, rel_err(f + g * de, d))
                if kappa == 0.0:
                    f3 = rp.k3(t, x, p, env, density=density) @ rp.regressor(x)
                    assert abs(f3 - f[2]) <= 1e-10 * (1.0 + abs(f[2]))
    assert worst < 1e-10, worst


def test_reference_matches_derivation_numbers():
    p, env = rp.torpedo_533(), rp.torpedo_533_environment()
    water = [20.0, 0.0, 0.0, 0.0, -50.0, 0.0]
    k = rp.k3(0.0, water, p, env)
    np.testing.assert_allclose(k[:4], [-3.6e-3, -4.04e-2, 0.395, -3.8e-2], rtol=0.02)
    assert k[4] == 0.0
    assert rp.f3_g3(0, water, p, env)[1] == pytest.approx(-20.2, abs=0.05)
    assert rp.f3_g3(0, [33, 0, 0, 0, -50, 0], p, env)[1] == pytest.approx(-55.1, abs=0.05)
    assert rp.f3_g3(0, [33, 0, 0, 0, 50, 0], p, env)[1] == pytest.approx(-0.114, abs=0.001)
    assert rp.f3_g3(0, [75, 0, 0, 0, 50, 0], p, env)[1] == pytest.approx(-0.587, abs=0.001)


def test_reference_free_fall_does_not_spin():
    p = dict(rp.torpedo_533(), lambda11=0.0, lambda22=0.0, lambda26=0.0, lambda66=0.0,
             thrust=0.0)
    vac = rp.environment(rho_water=0.0, rho_air=0.0)
    for th in (0.3, 1.0, -2.0, 2.9):
        for x0 in (-50.0, 50.0):
            d = rp.rhs_body(0, rp.paper_to_body([10, 0.1, 0, th, x0, 0]), 0.1, p, vac)
            assert abs(d[2]) < 1e-15
            np.testing.assert_allclose(d[:2], [-9.80665 * math.cos(th), 9.80665 * math.sin(th)],
                                       atol=1e-13)
    q = dict(p, yc=0.05)
    d = rp.rhs_paper(0, [10, 0.1, 0, 0.3, 50, 0], 0.0, q, vac)
    # the corrected eq. (1) gives +G yc cos(theta)/(Jz - m xc^2) (docs/model.md)
    assert d[2] == pytest.approx(q["m"] * 9.80665 * 0.05 * math.cos(0.3)
                                 / (q["Jz"] - q["m"] * q["xc"] ** 2), rel=1e-12)
    assert abs(rp.rhs_paper(0, [10, 0.1, 0, 0.3, 50, 0], 0.0, q, vac, yc_inertia=True)[2]) < 1e-15


def test_reference_sigma_dot_is_the_time_derivative_of_sigma():
    p, env = rp.torpedo_533(), rp.torpedo_533_environment()
    for th in (0.4, 2.6, -0.9):
        X = rp.paper_to_body([25, 0.1, 0.3, th, -1.0, 0])
        d = rp.rhs_body(0, X, 0, p, env)
        sd = rp.wetted(X[4], X[3], p["L"], 0.0, d[4], X[2])[2]
        h = 1e-6
        s = lambda Y: rp.wetted(Y[4], Y[3], p["L"])[0]  # noqa: E731
        assert sd == pytest.approx((s(X + h * d) - s(X - h * d)) / (2 * h), rel=1e-7)


# ---------------------------------------------------------------------------------------------
# presets and parameters
# ---------------------------------------------------------------------------------------------
def _check_fields(veh, ref, rel):
    for key, val in ref.items():
        if val is None or key in ("thrust",):
            continue
        got = getattr(veh, key)
        assert got == pytest.approx(val, rel=rel, abs=1e-12), f"{key}: hsuv {got} spec {val}"


def test_preset_torpedo_533(hsuv):
    veh, env = vehicle_and_env(hsuv, "torpedo_533")
    _check_fields(veh, rp.torpedo_533(), 1e-12)
    assert veh.S == pytest.approx(0.22312, rel=2e-5)
    assert veh.V == pytest.approx(1.13793, rel=2e-5)
    for t in (0.0, 1.0, 7.5, 100.0):
        assert veh.thrust.value(t) == pytest.approx(29419.95, rel=1e-12)
    assert (env.rho_water, env.rho_air, env.g, env.x_s) == (1025.0, 1.225, 9.80665, 0.0)
    assert veh.m * env.g == pytest.approx(15690.6, abs=0.05)
    assert env.rho_water * env.g * veh.V == pytest.approx(11438.2, abs=0.05)


def test_preset_nps_auv2(hsuv):
    veh, env = vehicle_and_env(hsuv, "nps_auv2")
    _check_fields(veh, rp.nps_auv2(), 1e-12)
    assert env.rho_water == 1000.0 and env.g == 9.8
    assert veh.V == pytest.approx(veh.m / env.rho_water, rel=1e-12)
    assert veh.S == pytest.approx(28.09, rel=1e-12)


def test_preset_remus100(hsuv):
    veh, env = vehicle_and_env(hsuv, "remus100")
    ref = rp.remus100()
    ref.pop("V")
    _check_fields(veh, ref, 1e-12)
    assert env.rho_water == 1030.0
    assert env.rho_water * env.g * veh.V - veh.m * env.g == pytest.approx(3.34, abs=1e-3)


def test_thrust_profiles(hsuv):
    T = hsuv.Thrust
    assert T.constant(123.0).value(5.0) == 123.0
    r = T.ramp(100.0, 3.0)
    assert r.value(0.0) == 100.0 and r.value(2.0) == pytest.approx(106.0)
    tab = T.table([0.0, 1.0, 3.0], [0.0, 10.0, 10.0])
    for t, val in ((-1.0, 0.0), (0.0, 0.0), (0.5, 5.0), (1.0, 10.0), (2.0, 10.0), (3.0, 10.0),
                   (9.0, 10.0)):
        assert tab.value(t) == pytest.approx(val, abs=1e-12), t
    tab2 = T.table([0.0, 2.0], [4.0, 8.0])
    assert tab2.value(1.5) == pytest.approx(7.0) and tab2.value(5.0) == 8.0


def test_model_default_environment(hsuv):
    veh = hsuv.presets.torpedo_533()
    m0 = hsuv.Model(veh)
    m1 = hsuv.Model(veh, hsuv.Environment())
    x = np.array([20.0, 0.05, 0.1, 0.2, -1.0, 0.0])
    np.testing.assert_allclose(m0.derivatives(0.5, x, 0.1), m1.derivatives(0.5, x, 0.1),
                               rtol=1e-15, atol=0)


# ---------------------------------------------------------------------------------------------
# derivatives against the reference
# ---------------------------------------------------------------------------------------------
CASES = [(preset, density, kappa, yci)
         for preset in PRESETS for density in ("physical", "paper")
         for kappa in (0.0, 0.5, 1.0) for yci in (False, True)]


@pytest.mark.parametrize("preset,density,kappa,yc_inertia", CASES)
def test_derivatives_match_reference(hsuv, preset, density, kappa, yc_inertia):
    veh, env = vehicle_and_env(hsuv, preset)
    if veh.yc == 0.0:
        veh.yc = 0.04  # exercise the yc terms (gravity moment, and inertia when enabled)
    model = hsuv.Model(veh, env, exit_model="wetted_length", density=density, kappa=kappa,
                       yc_inertia=yc_inertia)
    p, e = rp.params_from_object(veh), rp.env_from_object(env)
    worst = {k: 0.0 for k in SIGMA_KINDS}
    for kind, x, de, t in states(zlib.crc32(repr((preset, density, kappa, yc_inertia)).encode()),
                                 p["L"], e["x_s"]):
        got = np.asarray(model.derivatives(t, x, de), dtype=float)
        assert got.shape == (6,)
        ref = rp.rhs_paper(t, x, de, p, e, density=density, kappa=kappa, yc_inertia=yc_inertia)
        err = rel_err(got, ref)
        worst[kind] = max(worst[kind], err)
        assert err < REL_TOL, (f"{preset} {density} kappa={kappa} yc_inertia={yc_inertia} "
                               f"{kind} x={x.tolist()} de={de} t={t}\n hsuv={got.tolist()}\n "
                               f"ref ={ref.tolist()}\n rel err {err:.3e}")
    for k, v in worst.items():
        record(f"derivatives/{k}", v)
    print(f"max rel diff {preset} {density} k={kappa} yci={yc_inertia}: {worst}")


@pytest.mark.parametrize("kappa", [0.0, 1.0])
@pytest.mark.parametrize("density", ["physical", "paper"])
def test_switch_model_derivatives(hsuv, density, kappa):
    veh, env = vehicle_and_env(hsuv, "torpedo_533")
    model = hsuv.Model(veh, env, exit_model="switch", density=density, kappa=kappa)
    p, e = rp.params_from_object(veh), rp.env_from_object(env)
    for kind, x, de, t in states(7, p["L"], e["x_s"]):
        got = model.derivatives(t, x, de)
        ref = rp.rhs_paper(t, x, de, p, e, exit_model="switch", density=density, kappa=kappa,
                           in_air=bool(x[4] > e["x_s"]))
        err = rel_err(got, ref)
        record("derivatives/switch", err)
        assert err < REL_TOL, (kind, x.tolist(), got, ref, err)


def test_derivatives_accepts_lists_and_rejects_bad_x(hsuv):
    veh, env = vehicle_and_env(hsuv, "torpedo_533")
    model = hsuv.Model(veh, env)
    x = [20.0, 0.0, 0.0, 0.0, -10.0, 0.0]
    np.testing.assert_allclose(model.derivatives(0.0, x, 0.0),
                               model.derivatives(0.0, np.array(x), 0.0), rtol=0, atol=0)
    with pytest.raises(ValueError):
        model.derivatives(0.0, x[:5], 0.0)
    with pytest.raises(ValueError):
        model.derivatives(0.0, x + [1.0], 0.0)
    with pytest.raises(ValueError):
        model.derivatives(0.0, [20.0, float("nan"), 0.0, 0.0, -10.0, 0.0], 0.0)


# ---------------------------------------------------------------------------------------------
# closed forms, affine form, Lie derivatives, regressor
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("density", ["physical", "paper"])
def test_f3_g3_closed_form_vs_numerical_solve(hsuv, preset, density):
    veh, env = vehicle_and_env(hsuv, preset)
    model = hsuv.Model(veh, env, density=density)
    p, e = rp.params_from_object(veh), rp.env_from_object(env)
    for kind, x, de, t in states(11, p["L"], e["x_s"]):
        f3, g3 = model.f3_g3(t, x)
        # numerical mass-matrix solve: omega_dot at delta 0 and the delta slope
        w0 = rp.rhs_paper(t, x, 0.0, p, e, density=density)[2]
        w1 = rp.rhs_paper(t, x, 1.0, p, e, density=density)[2]
        rf3, rg3 = rp.f3_g3(t, x, p, e, density=density)
        scale = abs(w0) + abs(w1) + 1e-12
        assert abs(f3 - w0) < 1e-10 * scale, (kind, x.tolist(), f3, w0)
        assert abs(g3 - (w1 - w0)) < 1e-10 * scale, (kind, x.tolist(), g3, w1 - w0)
        record("f3_g3/closed_vs_solve", max(abs(f3 - rf3) / scale, abs(g3 - rg3) / scale))
        assert f3 == pytest.approx(rf3, rel=1e-11, abs=1e-12 * scale)
        assert g3 == pytest.approx(rg3, rel=1e-11, abs=1e-12 * scale)


@pytest.mark.parametrize("kappa,yc_inertia", [(0.5, False), (1.0, False), (0.0, True),
                                              (1.0, True)])
def test_f3_g3_consistent_with_derivatives_general(hsuv, kappa, yc_inertia):
    """omega_dot == f3 + g3 delta_e must hold for every model option (the shed added-mass term
    and the yc inertia enter f3; the closed forms of the affine form cover kappa = 0 only)."""
    veh, env = vehicle_and_env(hsuv, "torpedo_533")
    veh.yc = 0.04
    model = hsuv.Model(veh, env, kappa=kappa, yc_inertia=yc_inertia)
    p, e = rp.params_from_object(veh), rp.env_from_object(env)
    for kind, x, de, t in states(13, p["L"], e["x_s"]):
        f3, g3 = model.f3_g3(t, x)
        ref = rp.rhs_paper(t, x, de, p, e, kappa=kappa, yc_inertia=yc_inertia)[2]
        assert f3 + g3 * de == pytest.approx(ref, rel=1e-9, abs=1e-10), (kind, x.tolist(), de)


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("kappa", [0.0, 1.0])
def test_affine_consistency(hsuv, preset, kappa):
    veh, env = vehicle_and_env(hsuv, preset)
    model = hsuv.Model(veh, env, kappa=kappa)
    p, e = rp.params_from_object(veh), rp.env_from_object(env)
    for kind, x, de, t in states(17, p["L"], e["x_s"]):
        f, g = model.affine(t, x)
        f, g = np.asarray(f, dtype=float), np.asarray(g, dtype=float)
        assert f.shape == (6,) and g.shape == (6,)
        assert np.all(g[3:] == 0.0)
        d = np.asarray(model.derivatives(t, x, de))
        assert rel_err(f + g * de, d) < 1e-11, (kind, x.tolist(), f + g * de, d)
        rf, rg = rp.affine(t, x, p, e, kappa=kappa)
        err = max(rel_err(f, rf), rel_err(g, rg))
        record("affine", err)
        assert err < REL_TOL, (kind, x.tolist(), f, rf, g, rg)
        assert f[3] == x[2]


def test_lie_derivatives(hsuv):
    veh, env = vehicle_and_env(hsuv, "torpedo_533")
    model = hsuv.Model(veh, env)
    p, e = rp.params_from_object(veh), rp.env_from_object(env)
    for kind, x, de, t in states(19, p["L"], e["x_s"]):
        lie = model.lie_derivatives(t, x)
        assert set(lie) >= {"Lg_h", "Lf_h", "LgLf_h", "Lf2_h"}
        f3, g3 = rp.f3_g3(t, x, p, e)
        assert lie["Lg_h"] == 0.0
        assert lie["Lf_h"] == x[2]
        assert lie["LgLf_h"] == pytest.approx(g3, rel=1e-11)
        assert lie["Lf2_h"] == pytest.approx(f3, rel=1e-11, abs=1e-12)
        hf3, hg3 = model.f3_g3(t, x)
        assert lie["LgLf_h"] == pytest.approx(hg3, rel=1e-14) and \
            lie["Lf2_h"] == pytest.approx(hf3, rel=1e-14, abs=1e-15)


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("density", ["physical", "paper"])
def test_regressor_form_of_f3(hsuv, preset, density):
    veh, env = vehicle_and_env(hsuv, preset)
    model = hsuv.Model(veh, env, density=density)
    p, e = rp.params_from_object(veh), rp.env_from_object(env)
    for kind, x, de, t in states(23, p["L"], e["x_s"]):
        d = np.asarray(model.regressor(x), dtype=float)
        k = call_k3(model, t, x)
        assert d.shape == (5,) and k.shape == (5,)
        np.testing.assert_allclose(d, rp.regressor(x), rtol=1e-14, atol=0)
        rk = rp.k3(t, x, p, e, density=density)
        assert rel_err(k, rk) < 1e-11, (kind, x.tolist(), k, rk)
        f3, _ = model.f3_g3(t, x)
        assert k @ d == pytest.approx(f3, rel=1e-10, abs=1e-11), (kind, x.tolist())
    if preset == "torpedo_533":
        air = np.array([30.0, 0.1, 0.2, 0.3, 50.0, 0.0])
        k = call_k3(model, 0.0, air)
        assert abs(k[0]) < 1e-15 and abs(k[3]) < 1e-12 and k[4] == 0.0


def test_k3_default_values(hsuv):
    veh, env = vehicle_and_env(hsuv, "torpedo_533")
    model = hsuv.Model(veh, env)
    k = call_k3(model, 0.0, [20.0, 0.0, 0.0, 0.0, -50.0, 0.0])
    np.testing.assert_allclose(k[:4], [-3.6e-3, -4.04e-2, 0.395, -3.8e-2], rtol=0.02)
    ka = call_k3(model, 0.0, [20.0, 0.0, 0.0, 0.0, 50.0, 0.0])
    np.testing.assert_allclose(ka[1:3], [-8.1e-5, 8.1e-4], rtol=0.02)


def test_k3_signature(hsuv):
    """The documented API is model.k3(t, x) (like f3_g3(t, x))."""
    veh, env = vehicle_and_env(hsuv, "torpedo_533")
    model = hsuv.Model(veh, env)
    x = [20.0, 0.0, 0.1, 0.2, -50.0, 0.0]
    k = np.asarray(model.k3(0.0, x), dtype=float)
    assert k.shape == (5,)


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("density", ["physical", "paper"])
def test_g3_negative(hsuv, preset, density):
    veh, env = vehicle_and_env(hsuv, preset)
    model = hsuv.Model(veh, env, density=density)
    for kind, x, de, t in states(29, veh.L, env.x_s, n=25):
        assert model.f3_g3(t, x)[1] < 0.0, (kind, x.tolist())
    # g3 of the default vehicle, computed independently of hsuv: -20.2 in water at 20 m/s, -0.114 in air at 33 m/s
    if preset == "torpedo_533" and density == "physical":
        assert model.f3_g3(0, [20, 0, 0, 0, -50, 0])[1] == pytest.approx(-20.2, abs=0.05)
        assert model.f3_g3(0, [33, 0, 0, 0, 50, 0])[1] == pytest.approx(-0.114, abs=0.001)


# ---------------------------------------------------------------------------------------------
# free fall, water exit
# ---------------------------------------------------------------------------------------------
def _vacuum_vehicle(hsuv, yc=0.0):
    veh = hsuv.presets.torpedo_533()
    veh.lambda11 = veh.lambda22 = veh.lambda26 = veh.lambda66 = 0.0
    veh.thrust = hsuv.Thrust.constant(0.0)
    veh.yc = yc
    return veh


@pytest.mark.parametrize("x0", [50.0, -50.0])
def test_free_fall_does_not_spin(hsuv, x0):
    env = hsuv.Environment(rho_water=1e-9, rho_air=1e-12)
    g = env.g
    for yc, yci in ((0.0, False), (0.05, True), (-0.08, True)):
        model = hsuv.Model(_vacuum_vehicle(hsuv, yc), env, yc_inertia=yci)
        for th in (0.3, 1.0, -2.0, 2.9):
            x = [10.0, 0.1, 0.0, th, x0, 0.0]
            d = model.derivatives(0.0, x, 0.1)
            assert abs(d[2]) < 1e-9, (yc, yci, th, d[2])
            X = rp.paper_to_body(x)
            # free fall: body acceleration is gravity, (-g cos th, g sin th)
            vdot = math.cos(0.1) * (-g * math.cos(th)) - math.sin(0.1) * (g * math.sin(th))
            assert d[0] == pytest.approx(vdot, abs=1e-8)
            assert np.allclose(d[4:], [X[0] * math.cos(th) - X[1] * math.sin(th),
                                       X[0] * math.sin(th) + X[1] * math.cos(th)], atol=1e-12)


def test_free_fall_yc_without_inertia_spins_as_derived(hsuv):
    """Eq. (1) without the yc inertia spins in free fall. Solving the corrected eq. (1)
    gives omega_dot = +G yc cos(theta)/(Jz - m xc^2) (docs/errata.md, docs/model.md)."""
    env = hsuv.Environment(rho_water=1e-9, rho_air=1e-12)
    veh = _vacuum_vehicle(hsuv, 0.05)
    d = hsuv.Model(veh, env, yc_inertia=False).derivatives(0.0, [10, 0.1, 0, 0.3, 50, 0], 0.0)
    assert d[2] == pytest.approx(veh.m * env.g * 0.05 * math.cos(0.3)
                                 / (veh.Jz - veh.m * veh.xc ** 2), rel=1e-8)


@pytest.mark.parametrize("theta", [0.0, 0.5, -1.0, math.pi, 2.5])
def test_sigma_through_exit(hsuv, theta):
    veh, env = vehicle_and_env(hsuv, "torpedo_533")
    model = hsuv.Model(veh, env)
    half = 0.5 * veh.L * abs(math.cos(theta))
    xs = np.linspace(-half - 2.0, half + 2.0, 401)
    sig = np.array([model.wetted_fraction([20.0, 0.0, 0.0, theta, x0, 0.0]) for x0 in xs])
    assert np.all(np.diff(sig) <= 0.0), "sigma must not increase as the body rises"
    ref = np.clip(0.5 - xs / (veh.L * abs(math.cos(theta))), 0.0, 1.0)
    np.testing.assert_allclose(sig, ref, rtol=0, atol=1e-14)
    assert sig[0] == 1.0 and sig[-1] == 0.0


def test_sigma_degenerate_horizontal(hsuv):
    veh, env = vehicle_and_env(hsuv, "torpedo_533")
    model = hsuv.Model(veh, env)
    for th in (math.pi / 2, -math.pi / 2):
        assert model.wetted_fraction([20, 0, 0, th, -1e-3, 0]) == 1.0
        assert model.wetted_fraction([20, 0, 0, th, 1e-3, 0]) == 0.0
        x = np.array([20, 0.05, 0.1, th, -0.1, 0])
        p, e = rp.params_from_object(veh), rp.env_from_object(env)
        assert rel_err(model.derivatives(0, x, 0.1), rp.rhs_paper(0, x, 0.1, p, e)) < REL_TOL


@pytest.mark.parametrize("density", ["physical", "paper"])
def test_no_buoyancy_or_added_mass_after_tail_leaves(hsuv, density):
    veh, env = vehicle_and_env(hsuv, "torpedo_533")
    big = hsuv.presets.torpedo_533()
    big.V *= 3.0
    for name in ("lambda11", "lambda22", "lambda26", "lambda66"):
        setattr(big, name, 7.0 * getattr(big, name))
    m0 = hsuv.Model(veh, env, density=density, kappa=1.0)
    m1 = hsuv.Model(big, env, density=density, kappa=1.0)
    p, e = rp.params_from_object(veh), rp.env_from_object(env)
    for kind, x, de, t in states(31, veh.L, env.x_s, kinds=("air",)):
        d0 = np.asarray(m0.derivatives(t, x, de))
        d1 = np.asarray(m1.derivatives(t, x, de))
        np.testing.assert_allclose(d0, d1, rtol=1e-13, atol=1e-13)
        # sigma = 0 exactly: the reference switch model in air
        ref = rp.rhs_paper(t, x, de, p, e, exit_model="switch", density=density, in_air=True)
        assert rel_err(d0, ref) < REL_TOL, (x.tolist(), d0, ref)
        assert model_sigma(m0, x) == 0.0


def model_sigma(model, x):
    return model.wetted_fraction(x)


# ---------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("field,value,pattern", [
    ("m", -1.0, r"\bm\b"),
    ("m", 0.0, r"\bm\b"),
    ("L", 0.0, r"\bL\b"),
    ("L", -6.0, r"\bL\b"),
    ("S", 0.0, r"\bS\b"),
    ("S", -0.1, r"\bS\b"),
])
def test_vehicle_validation(hsuv, field, value, pattern):
    veh = hsuv.presets.torpedo_533()
    veh.validate()  # the preset is valid
    setattr(veh, field, value)
    with pytest.raises(ValueError, match=pattern):
        veh.validate()
    with pytest.raises(ValueError, match=pattern):
        hsuv.Model(veh)


def test_environment_validation(hsuv):
    veh = hsuv.presets.torpedo_533()
    with pytest.raises(ValueError, match="rho_air"):
        hsuv.Model(veh, hsuv.Environment(rho_water=1.0, rho_air=2.0))


@pytest.mark.parametrize("kwargs,pattern", [
    (dict(kappa=-0.1), "kappa"),
    (dict(kappa=1.5), "kappa"),
    (dict(exit_model="teleport"), None),
    (dict(density="vacuum"), None),
])
def test_model_option_validation(hsuv, kwargs, pattern):
    veh = hsuv.presets.torpedo_533()
    with pytest.raises(ValueError, match=pattern):
        hsuv.Model(veh, hsuv.Environment(), **kwargs)


def test_valid_edge_options_accepted(hsuv):
    veh = hsuv.presets.torpedo_533()
    for kappa in (0.0, 1.0):
        for exit_model in ("wetted_length", "switch"):
            for density in ("physical", "paper"):
                hsuv.Model(veh, hsuv.Environment(), exit_model=exit_model, density=density,
                           kappa=kappa, yc_inertia=True)
