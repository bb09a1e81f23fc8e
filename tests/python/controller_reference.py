"""Independent NumPy transcription of the corrected control laws (docs/controllers.md).

Written from the equations only; it never imports hsuv, so the controller tests can use it
as an oracle. The controller's model (f3h, g3h) is computed here from the closed forms of the
affine form (docs/model.md) with the nominal parameters (torpedo_533), at the immersion the
controller model selects:

* ``water``: sigma = 1 (the paper keeps the controller designed for the water),
* ``air``: sigma = 0,
* ``scheduled``: the line-body wetted fraction sigma(x0, theta) (docs/model.md).

Public state order: x = [v, alpha, omega, theta, x0, y0] (SI units, radians).
"""
from __future__ import annotations

import math

import numpy as np

DEG = math.pi / 180.0
TONNE_FORCE = 9806.65  # N
SCALE = np.array([6.0, 45.0, 6.0, 1.0, 1.0])


# --------------------------------------------------------------------------------------------
# Nominal parameters, typed in by hand
# --------------------------------------------------------------------------------------------
def torpedo_533():
    L, d = 6.0, 0.533
    S = math.pi * d * d / 4.0
    return dict(L=L, S=S, V=0.85 * S * L, m=1600.0, Jz=4200.0, xc=-0.03, yc=0.0,
                lambda11=80.0, lambda22=1170.0, lambda26=-80.0, lambda66=3000.0,
                Cx=0.20, Cy_alpha=3.0, Cy_delta=1.2, Cy_omega=1.2,
                mz_alpha=0.40, mz_delta=-0.54, mz_omega=-0.70,
                T=3.0 * TONNE_FORCE, delta_max=30.0 * DEG)


def environment():
    return dict(rho_water=1025.0, rho_air=1.225, g=9.80665, x_s=0.0)


# --------------------------------------------------------------------------------------------
# Immersion and medium (docs/model.md, Water exit)
# --------------------------------------------------------------------------------------------
def wetted(x0, theta, p, env):
    """(sigma, s_b) of the line-body model."""
    c = math.cos(theta)
    depth = env["x_s"] - x0
    if abs(c) < 1e-12:
        return (1.0 if depth > 0 else 0.0), 0.0
    sigma = min(max(0.5 + depth / (p["L"] * abs(c)), 0.0), 1.0)
    s_b = math.copysign(1.0, c) * (sigma - 1.0) * p["L"] / 2.0
    return sigma, s_b


def controller_immersion(which, x, p, env):
    if which == "water":
        return 1.0, 0.0
    if which == "air":
        return 0.0, 0.0
    if which == "scheduled":
        return wetted(x[4], x[3], p, env)
    raise ValueError(which)


def density(sigma, env, mode):
    if mode == "paper":
        return env["rho_water"]
    return env["rho_air"] + sigma * (env["rho_water"] - env["rho_air"])


# --------------------------------------------------------------------------------------------
# Pitch channel in normal form: omega_dot = f3 + g3 delta_e
# --------------------------------------------------------------------------------------------
def f3_g3(x, sigma, s_b, p, env, mode="physical"):
    v, alpha, w, theta = x[0], x[1], x[2], x[3]
    rho = density(sigma, env, mode)
    G = p["m"] * env["g"]
    B = sigma * env["rho_water"] * env["g"] * p["V"]
    dG = G - B
    l22, l26, l66 = sigma * p["lambda22"], sigma * p["lambda26"], sigma * p["lambda66"]
    a = p["m"] + l22
    b = p["m"] * p["xc"] + l26
    c = p["Jz"] + l66
    D = a * c - b * b
    q = 0.5 * rho * v * v
    S, L = p["S"], p["L"]
    wbar = w * L / v
    M_B = -s_b * B * math.sin(theta)
    Y0 = q * S * (p["Cy_alpha"] * alpha + p["Cy_omega"] * wbar) + dG * math.sin(theta) - p["m"] * v * math.cos(alpha) * w
    M0 = (q * S * L * (p["mz_alpha"] * alpha + p["mz_omega"] * wbar)
          + G * (p["yc"] * math.cos(theta) + p["xc"] * math.sin(theta)) + M_B
          - p["m"] * p["xc"] * v * math.cos(alpha) * w)
    Yd = q * S * p["Cy_delta"]
    Md = q * S * L * p["mz_delta"]
    return (a * M0 - b * Y0) / D, (a * Md - b * Yd) / D


def regressor(x):
    """d(x) = [v omega cos(alpha), -v^2 alpha, -v omega, sin(theta), cos(theta)] (eq. 10)."""
    v, alpha, w, theta = x[0], x[1], x[2], x[3]
    return np.array([v * w * math.cos(alpha), -v * v * alpha, -v * w, math.sin(theta), math.cos(theta)])


# --------------------------------------------------------------------------------------------
# Laws (docs/controllers.md)
# --------------------------------------------------------------------------------------------
def switching(kind, s, delta):
    if kind == "sign":
        return float(np.sign(s))
    if kind == "boundary_layer":
        return s / (abs(s) + delta)
    if kind == "saturation":
        return min(max(s / delta, -1.0), 1.0)
    raise ValueError(kind)


def errors(x, z1r, z2r):
    return x[3] - z1r, x[2] - z2r


def model_terms(x, which, p, env, mode):
    sigma, s_b = controller_immersion(which, x, p, env)
    f3, g3 = f3_g3(x, sigma, s_b, p, env, mode)
    return f3, g3, sigma


def fl_law(x, z1r, z2r, z2r_dot, kp, kd, which="water", p=None, env=None, mode="physical"):
    p, env = p or torpedo_533(), env or environment()
    e1, e2 = errors(x, z1r, z2r)
    f3, g3, _ = model_terms(x, which, p, env, mode)
    return (z2r_dot - f3 - kd * e2 - kp * e1) / g3


def smc_law(x, z1r, z2r, z2r_dot, c, k, q_s, delta, kind="boundary_layer", which="water", p=None, env=None,
            mode="physical"):
    """Returns (delta_cmd, s)."""
    p, env = p or torpedo_533(), env or environment()
    e1, e2 = errors(x, z1r, z2r)
    s = c * e1 + e2
    f3, g3, _ = model_terms(x, which, p, env, mode)
    return (z2r_dot - f3 - c * e2 - k * s - q_s * switching(kind, s, delta)) / g3, s


def dbar(x, sigma, regressor_kind, density_scaled, env, mode, scale=SCALE, weights=np.ones(5)):
    r = density(sigma, env, mode) / env["rho_water"] if density_scaled else 1.0
    d = regressor(x) / scale
    if regressor_kind == "vector":
        return r * d
    return np.array([r * float(np.dot(weights, d))])


def absmc_law(x, z1r, z2r, z2r_dot, phihat, c, k, q_s, delta, gamma, kind="boundary_layer",
              regressor_kind="vector", phi_max=50.0, backstep=True, density_scaled=True, saturation_fade=True,
              phi_reference=None, which="water", p=None, env=None, mode="physical"):
    """Adaptive backstepping SMC, eqs. (12)-(13) corrected.
    Returns (delta_cmd, s, V, phihat_dot)."""
    p, env = p or torpedo_533(), env or environment()
    phihat = np.asarray(phihat, dtype=float)
    e1, e2 = errors(x, z1r, z2r)
    s = c * e1 + e2
    f3, g3, sigma = model_terms(x, which, p, env, mode)
    psi = dbar(x, sigma, regressor_kind, density_scaled, env, mode)
    num = z2r_dot - f3 - c * e2 - (e1 if backstep else 0.0) - float(phihat @ psi) - k * s - q_s * switching(kind, s, delta)
    u = num / g3
    dmax = p["delta_max"]
    mu = min(max((1.1 * dmax - abs(u)) / (0.1 * dmax), 0.0), 1.0) if saturation_fade else 1.0
    rate = mu * gamma * psi * s
    out = (phihat >= phi_max) & (rate > 0) | (phihat <= -phi_max) & (rate < 0)
    rate = np.where(out, 0.0, rate)
    ref = np.zeros(phihat.size) if phi_reference is None else np.asarray(phi_reference, dtype=float)[: phihat.size]
    tilde = ref - phihat
    V = 0.5 * ((e1 * e1 if backstep else 0.0) + s * s) + 0.5 * float(tilde @ tilde) / gamma
    return u, s, V, rate


def pid_law(x, z1r, z2r, integral, kp, ki, kd, k_aw, delta_max):
    """u = kp e1 + ki I + kd e2, I_dot = e1 + k_aw (sat(u) - u)/ki (back-calculation)."""
    e1, e2 = errors(x, z1r, z2r)
    u = kp * e1 + ki * integral + kd * e2
    sat = min(max(u, -delta_max), delta_max)
    return u, e1 + k_aw * (sat - u) / ki


# --------------------------------------------------------------------------------------------
# Reference model (eq. (5) corrected): state space for scipy.signal.lsim
# --------------------------------------------------------------------------------------------
def reference_state_space(k1, k2):
    A = np.array([[0.0, 1.0], [-k1, -k2]])
    B = np.array([[0.0], [k1]])
    C = np.eye(2)
    Dm = np.zeros((2, 1))
    return A, B, C, Dm


def reference_step_analytic(t, k1, k2, amplitude, z10, z20):
    """z1r(t) of z'' + k2 z' + k1 z = k1 A (underdamped), z(0) = z10, z'(0) = z20."""
    wn = math.sqrt(k1)
    zeta = k2 / (2.0 * wn)
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    C1 = z10 - amplitude
    C2 = (z20 + zeta * wn * C1) / wd
    t = np.asarray(t, dtype=float)
    return amplitude + np.exp(-zeta * wn * t) * (C1 * np.cos(wd * t) + C2 * np.sin(wd * t))
