"""Exact Jacobians from Python: Model.linearize and Simulator.linearize against central
differences of the double right-hand side, hand-derived entries, and refusals."""
import numpy as np
import pytest

import hsuv
from hsuv import _core

POINTS = {
    "submerged": np.array([30.0, 0.05, 0.2, 0.4, -8.0, 1.0]),
    "crossing": np.array([33.0, -0.03, 0.1, 0.6, 0.5, 2.0]),
    "air": np.array([28.0, 0.08, -0.3, 0.5, 6.0, 5.0]),
}


def central_differences(f, x, rel=1e-6):
    f0 = np.asarray(f(x))
    J = np.empty((f0.size, x.size))
    for j in range(x.size):
        h = rel * max(abs(x[j]), 1.0)
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (np.asarray(f(xp)) - np.asarray(f(xm))) / (2 * h)
    return J


def relative_error(A, B):
    scale = max(1e-6 * np.abs(B).max(), 1e-9)
    return float(np.max(np.abs(A - B) / np.maximum(np.abs(B), scale)))


@pytest.mark.parametrize("density", ["physical", "paper"])
@pytest.mark.parametrize("point", sorted(POINTS))
def test_plant_jacobians_match_central_differences(density, point):
    model = hsuv.Model(density=density, kappa=0.5)
    x, u = POINTS[point], 0.07
    A, B = model.linearize(0.3, x, u)
    assert A.shape == (6, 6) and B.shape == (6,)
    A_fd = central_differences(lambda z: model.derivatives(0.3, z, u), x)
    B_fd = central_differences(lambda d: model.derivatives(0.3, x, d[0]), np.array([u]))[:, 0]
    assert relative_error(A, A_fd) < 1e-6
    assert relative_error(B, B_fd) < 1e-6


def test_plant_jacobian_hand_derived_entries():
    model = hsuv.Model()
    x = POINTS["submerged"]
    A, B = model.linearize(0.0, x, 0.1)
    v, a, th = x[0], x[1], x[3]
    np.testing.assert_array_equal(A[3], [0, 0, 1, 0, 0, 0])  # theta_dot = omega
    np.testing.assert_allclose(A[4, [0, 1, 3]], [np.cos(th - a), v * np.sin(th - a), -v * np.sin(th - a)], rtol=1e-13)
    np.testing.assert_allclose(A[5, [0, 1, 3]], [np.sin(th - a), -v * np.cos(th - a), v * np.cos(th - a)], rtol=1e-13)
    f3, g3 = model.f3_g3(0.0, x)
    assert B[2] == pytest.approx(g3, rel=1e-12)
    assert np.all(B[3:] == 0.0)


@pytest.mark.parametrize("name", ["paper-fig2", "paper-fig3"])
def test_closed_loop_jacobian_matches_central_differences(name):
    sim = _core.make_simulator(hsuv.load_scenario(name).config)
    x = POINTS["submerged"]
    n_ctrl = len(sim.controller_state_names)
    state = np.r_[x, x[3] - 0.01, x[2] + 0.02, 0.1 * np.arange(1, n_ctrl + 1)]
    lin = sim.linearize(1.0, state)
    assert lin.A.shape == (8 + n_ctrl, 8 + n_ctrl) and lin.B.shape == (8 + n_ctrl,)
    assert lin.states[:8] == ["v", "alpha", "omega", "theta", "x0", "y0", "z1r", "z2r"]
    assert lin.states[8:] == list(sim.controller_state_names)
    assert not lin.saturated
    A_fd = central_differences(lambda s: sim.linearize(1.0, s).state_dot, state)
    assert relative_error(lin.A, A_fd) < 1e-5
    # the reference model's rows: z1r_dot = z2r, z2r_dot = -k1 z1r - k2 z2r + k1 theta_c
    k1, k2 = sim.reference.k1, sim.reference.k2
    assert lin.A[6, 7] == 1.0 and lin.A[7, 6] == -k1 and lin.A[7, 7] == -k2 and lin.B[7] == k1
    with pytest.raises(ValueError, match="state must have"):
        sim.linearize(1.0, state[:5])


def test_refusals_name_the_field():
    model = hsuv.Model()
    with pytest.raises(ValueError, match=r"x\[0\] \(v\) must be > 0"):
        model.linearize(0.0, [0.0, 0, 0, 0, -5, 0], 0.0)
    with pytest.raises(ValueError, match="delta_e must be finite"):
        model.linearize(0.0, POINTS["submerged"], float("nan"))
