"""Control design (hsuv.linearize, hsuv.trim, hsuv.as_iosystem): the exact Jacobians against
python-control's numerical linearisation of the same system (with a tolerance from the
finite-difference error) and against central differences, hand-derived entries and a
hand-solved trim, trim points that stay put when simulated, python-control's own operating-point
search, and the refusals."""
import math
import subprocess
import sys

import numpy as np
import pytest

import hsuv
from hsuv import control_design

control = pytest.importorskip("control", minversion="0.10.2")  # find_operating_point

POINTS = {  # (density, state, elevator): away from the kinks of sigma at the ends of the crossing
    "submerged": ("physical", np.array([30.0, 0.05, 0.2, 0.4, -8.0, 1.0]), 0.07),
    "crossing": ("physical", np.array([33.0, -0.03, 0.1, 0.6, 0.5, 2.0]), -0.04),
    "air": ("physical", np.array([28.0, 0.08, -0.3, 0.5, 6.0, 5.0]), 0.1),
    "air_paper_density": ("paper", np.array([28.0, 0.08, -0.3, 0.5, 6.0, 5.0]), 0.1),
}
EPS_PC = 1e-6  # the forward-difference step of python-control's linearize (its default)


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


def forward_difference_bound(model, x, u, eps=EPS_PC):
    """What a forward difference of step eps may differ from the exact derivative: the
    truncation eps/2 |d2f/dx_j2| (the second derivative from central differences of the exact
    Jacobian's columns), doubled for safety, plus the rounding of f over eps."""
    k = 1e-4
    H = np.empty((6, 6))
    for j in range(6):
        xp, xm = x.copy(), x.copy()
        xp[j] += k
        xm[j] -= k
        H[:, j] = (model.linearize(0.0, xp, u)[0][:, j] - model.linearize(0.0, xm, u)[0][:, j]) / (2 * k)
    rounding = 8 * np.finfo(float).eps * (np.abs(model.derivatives(0.0, x, u)) + 1.0) / eps
    return eps * np.abs(H) + rounding[:, None], rounding


@pytest.mark.parametrize("point", sorted(POINTS))
def test_exact_jacobians_match_python_control_linearize(point):
    density, x, u = POINTS[point]
    model = hsuv.Model(density=density, kappa=0.5)
    lin = hsuv.linearize(model, x, u)
    numeric = control.linearize(hsuv.as_iosystem(model), x, [u])
    bound_A, bound_B = forward_difference_bound(model, x, u)
    assert np.all(np.abs(numeric.A - lin.A) <= bound_A), np.max(np.abs(numeric.A - lin.A) / bound_A)
    assert np.all(np.abs(numeric.B[:, 0] - lin.B[:, 0]) <= bound_B)
    # the bound is tight enough to catch an error: one percent in one entry is far outside it
    wrong = lin.A.copy()
    wrong[2, 1] *= 1.01
    assert np.abs(numeric.A - wrong)[2, 1] > bound_A[2, 1]


@pytest.mark.parametrize("point", sorted(POINTS))
def test_exact_jacobians_match_central_differences(point):
    density, x, u = POINTS[point]
    model = hsuv.Model(density=density)
    lin = hsuv.linearize(model, x, u, t=0.2)
    A_fd = central_differences(lambda z: model.derivatives(0.2, z, u), x)
    B_fd = central_differences(lambda d: model.derivatives(0.2, x, d[0]), np.array([u]))
    scale = np.maximum(np.abs(A_fd), 1e-6 * np.abs(A_fd).max())
    assert np.max(np.abs(lin.A - A_fd) / scale) < 1e-6
    assert np.max(np.abs(lin.B - B_fd) / np.maximum(np.abs(B_fd), 1e-6 * np.abs(B_fd).max())) < 1e-6
    assert lin.regime == point.split("_")[0]
    np.testing.assert_array_equal(lin.x_dot, model.derivatives(0.2, x, u))


def test_result_names_units_and_outputs():
    _, x, u = POINTS["submerged"]
    lin = hsuv.linearize(hsuv.Model(), x, u)
    assert lin.states == ("v", "alpha", "omega", "theta", "x0", "y0") and lin.inputs == ("delta_e",)
    assert lin.outputs == lin.states and np.array_equal(lin.C, np.eye(6)) and np.array_equal(lin.D, np.zeros((6, 1)))
    assert lin.A.shape == (6, 6) and lin.B.shape == (6, 1) and lin.u.tolist() == [u] and lin.delta_e == u
    assert control_design.UNITS["omega"] == "rad/s"
    pitch = hsuv.linearize(hsuv.Model(), x, u, outputs="theta")
    np.testing.assert_array_equal(pitch.C, [[0, 0, 0, 1, 0, 0]])
    ss = pitch.to_statespace(name="torpedo")
    assert ss.state_labels == list(lin.states) and ss.input_labels == ["delta_e"] and ss.output_labels == ["theta"]
    assert ss.name == "torpedo"
    np.testing.assert_array_equal(ss.A, lin.A)
    np.testing.assert_array_equal(ss.B, lin.B)
    sub = hsuv.linearize(hsuv.Model(), x, u, states=["v", "alpha", "omega", "theta"], outputs=["theta", "omega"])
    assert sub.A.shape == (4, 4) and sub.C.shape == (2, 4) and sub.outputs == ("theta", "omega")
    np.testing.assert_array_equal(sub.A, lin.A[:4, :4])


def test_hand_derived_entries():
    _, x, u = POINTS["submerged"]
    lin = hsuv.linearize(hsuv.Model(), x, u)
    v, a, th = x[0], x[1], x[3]
    np.testing.assert_array_equal(lin.A[3], [0, 0, 1, 0, 0, 0])  # d theta_dot / d omega = 1, nothing else
    np.testing.assert_allclose(lin.A[4, [0, 1, 3]], [np.cos(th - a), v * np.sin(th - a), -v * np.sin(th - a)],
                               rtol=1e-13)  # x0_dot = v cos(theta - alpha)
    assert np.all(lin.A[:, 5] == 0.0)  # y0 acts on nothing
    assert np.all(lin.A[:4, 4] == 0.0)  # submerged, the height acts on no dynamics


def test_vertical_climb_trim_is_the_hand_solved_one():
    """Straight up (theta = alpha = 0, yc = 0): the elevator is 0 and thrust = drag + weight -
    buoyancy, v = sqrt(2 (T - G + B) / (rho S Cx)); d v_dot / d v = -rho v S Cx / (m + lambda11)."""
    model = hsuv.Model()
    veh, env = model.vehicle, model.environment
    assert veh.yc == 0.0
    r = hsuv.trim(model, flight_path=math.pi / 2)
    T, G, B = veh.thrust.value(0.0), veh.m * env.g, env.rho_water * env.g * veh.V
    v_hand = math.sqrt(2 * (T - G + B) / (env.rho_water * veh.S * veh.Cx))
    assert r.success and r.held_free == ("x0", "y0") and r.solved_for == ("v", "theta", "delta_e")
    assert r.x[0] == pytest.approx(v_hand, rel=1e-12)
    assert abs(r.x[1]) < 1e-14 and abs(r.x[3]) < 1e-14 and abs(r.delta_e) < 1e-14
    assert r.flight_path == pytest.approx(math.pi / 2)
    A = r.linearize().A
    assert A[0, 0] == pytest.approx(-env.rho_water * v_hand * veh.S * veh.Cx / (veh.m + veh.lambda11), rel=1e-12)


TRIMS = {
    "pitch, free speed": dict(pitch=0.4),
    "pitch and speed, v_dot free": dict(pitch=0.4, speed=25.0),
    "pitch and speed, thrust solved": dict(pitch=0.4, speed=25.0, thrust="solve"),
    "level run": dict(flight_path=0.0),
    "climb 30 deg": dict(flight_path=math.radians(30.0)),
    "climb 30 deg towards -y0": dict(flight_path=math.radians(30.0), direction=-1),
    "dive 20 deg at 20 m/s": dict(flight_path=math.radians(-20.0), speed=20.0, thrust="solve"),
    "air, paper density": dict(flight_path=0.0, x0=50.0),
}


@pytest.mark.parametrize("case", sorted(TRIMS))
def test_trim_residuals_vanish(case):
    kw = dict(TRIMS[case])
    model = hsuv.Model(density="paper") if case.startswith("air") else hsuv.Model()
    r = hsuv.trim(model, **kw)
    assert r.success, r.message
    assert r.residual_norm < 1e-9
    assert r.x[2] == 0.0  # a straight run
    x_dot = r.model.derivatives(0.0, r.x, r.delta_e)  # recomputed, not the trim's own
    np.testing.assert_array_equal(x_dot, r.x_dot)
    free = [n for n in ("v", "alpha", "omega", "theta") if n not in r.held_free]
    assert np.max(np.abs(x_dot[[("v", "alpha", "omega", "theta").index(n) for n in free]])) < 1e-9
    assert ("v" in r.held_free) == ("speed" in kw and kw.get("thrust", "fixed") == "fixed")
    if "speed" in kw:
        assert r.x[0] == kw["speed"]
    if "pitch" in kw:
        assert r.x[3] == kw["pitch"]
    if "flight_path" in kw:
        assert r.flight_path == pytest.approx(kw["flight_path"], abs=1e-12)
        assert np.sign(x_dot[5]) == kw.get("direction", 1)  # travels towards +y0 or -y0
        assert x_dot[4] == pytest.approx(r.x[0] * math.sin(kw["flight_path"]), rel=1e-12, abs=1e-9)
    if kw.get("thrust") == "solve":
        assert r.model is not model and r.model.vehicle.thrust.value(0.0) == r.thrust
    else:
        assert r.model is model and r.thrust == model.vehicle.thrust.value(0.0)
    assert r.regime == ("air" if case.startswith("air") else "submerged")


def test_trim_reads_the_thrust_at_t():
    vehicle = hsuv.presets.torpedo_533()
    vehicle.thrust = hsuv.Thrust.ramp(20000.0, 2000.0)
    model = hsuv.Model(vehicle)
    early, late = hsuv.trim(model, pitch=0.4, t=0.0), hsuv.trim(model, pitch=0.4, t=5.0)
    assert early.thrust == 20000.0 and late.thrust == 30000.0 and late.x[0] > early.x[0]
    assert late.success and np.max(np.abs(model.derivatives(5.0, late.x, late.delta_e)[:3])) < 1e-9
    lin = late.linearize()
    assert lin.t == 5.0 and np.max(np.abs(lin.x_dot[:4])) < 1e-9


def test_speed_held_free_is_reported():
    model = hsuv.Model()
    slow = hsuv.trim(model, pitch=0.4, speed=25.0)
    full = hsuv.trim(model, pitch=0.4)
    assert slow.held_free == ("v", "x0", "y0") and slow.residual_names == ("alpha_dot", "omega_dot")
    assert slow.x_dot[0] > 1.0  # below the equilibrium speed the thrust accelerates the vehicle
    assert full.x[0] > 25.0 and abs(full.x_dot[0]) < 1e-9
    solved = hsuv.trim(model, pitch=0.4, speed=25.0, thrust="solve")
    assert solved.thrust < model.vehicle.thrust.value(0.0)  # less thrust holds the lower speed


def test_trim_point_stays_put_in_python_control_and_in_hsuv():
    model = hsuv.Model()
    r = hsuv.trim(model, flight_path=0.0, x0=-50.0)  # level and deep: stays submerged
    sys_ = hsuv.as_iosystem(model)
    T = np.linspace(0.0, 3.0, 31)
    resp = control.input_output_response(sys_, T, np.full_like(T, r.delta_e), r.x,
                                         solve_ivp_kwargs=dict(rtol=1e-11, atol=1e-11))
    drift = np.max(np.abs(resp.states[:4] - r.x[:4, None]), axis=1)
    assert np.all(drift < 1e-7), drift
    np.testing.assert_allclose(resp.states[5], r.x[5] + r.x_dot[5] * T, rtol=1e-9)
    traj = hsuv.simulate(model, r.x, t_end=3.0, elevator=r.delta_e, initial_elevator=r.delta_e)
    assert np.max(np.abs(traj.v - r.x[0])) < 1e-7 and np.max(np.abs(traj.theta - r.x[3])) < 1e-9
    # a point that is not a trim does move
    moved = control.input_output_response(sys_, T, np.full_like(T, r.delta_e + 0.01), r.x)
    assert np.max(np.abs(moved.states[3] - r.x[3])) > 1e-3


def test_python_control_finds_the_same_operating_point():
    model = hsuv.Model()
    r = hsuv.trim(model, pitch=0.4, speed=25.0)
    sys_ = hsuv.as_iosystem(model, outputs="theta")
    guess = r.x.copy()
    guess[1], guess[3] = 0.0, 0.3
    # fixed: v, omega, x0, y0; theta through its output; alpha and delta_e free; alpha_dot = omega_dot = 0
    op = control.find_operating_point(sys_, guess, [0.0], y0=[0.4], iy=[0], ix=[0, 2, 4, 5], iu=[], idx=[1, 2],
                                      return_result=True)
    assert op.result.success
    np.testing.assert_allclose(op.states, r.x, atol=1e-10)
    assert op.inputs[0] == pytest.approx(r.delta_e, abs=1e-10)


def test_poles_in_water_and_in_air():
    water = hsuv.trim(hsuv.Model(), flight_path=0.0).linearize(states=["v", "alpha", "omega", "theta"])
    assert water.poles().shape == (4,) and np.all(np.diff(water.poles().real) <= 0)
    np.testing.assert_allclose(np.sort_complex(water.poles()), np.sort_complex(np.linalg.eigvals(water.A)))
    # the same pitch rate damping in air is much weaker (air is ~840 times less dense)
    air = hsuv.linearize(hsuv.Model(), [30.0, 0.0, 0.0, 0.4, 20.0, 0.0], 0.0)
    assert air.regime == "air" and abs(air.A[2, 2]) < 1e-2 * abs(water.A[2, 2])
    assert abs(air.B[2, 0]) < 1e-2 * abs(water.B[2, 0])


def test_level_run_of_a_vehicle_with_low_cg_is_pendulum_stable_one_way_only():
    """nps_auv2 has yc < 0: its CG lies below the CB at theta = -pi/2 (travelling towards -y0)
    and above it at +pi/2; mirrored runs, whose slowest pole changes sign."""
    model = hsuv.Model(hsuv.presets.nps_auv2())
    assert model.vehicle.yc < 0
    slowest = {}
    for direction in (1, -1):
        r = hsuv.trim(model, flight_path=0.0, direction=direction, x0=-50.0)
        assert r.success and np.sign(r.x[3]) == direction
        slowest[direction] = r.linearize(states=["v", "alpha", "omega", "theta"]).poles()[0]
    assert slowest[-1].real < 0.0 < slowest[1].real


def test_closed_loop_wraps_simulator_linearize():
    scenario = hsuv.load_scenario("paper-fig3")
    sim = hsuv._core.make_simulator(scenario.config)
    _, x, _ = POINTS["submerged"]
    n = len(sim.controller_state_names)
    state = np.r_[x, x[3] - 0.01, x[2] + 0.02, 0.1 * np.arange(1, n + 1)]
    raw = sim.linearize(1.0, state)
    for system in (scenario, sim):
        lin = hsuv.linearize(system, state, t=1.0, outputs=["theta"])
        np.testing.assert_array_equal(lin.A, raw.A)
        np.testing.assert_array_equal(lin.B[:, 0], raw.B)
        assert lin.states == tuple(raw.states) and lin.inputs == ("theta_c",) and lin.outputs == ("theta",)
        assert lin.closed_loop and lin.delta_e == raw.delta_e and lin.saturated == raw.saturated
        ss = lin.to_statespace()
        assert ss.input_labels == ["theta_c"] and ss.state_labels[8:] == list(sim.controller_state_names)
    assert hsuv.linearize(scenario, state, t=1.0).u[0] == scenario.config.command.value(1.0)
    with pytest.raises(ValueError, match="delta_e: the closed loop"):
        hsuv.linearize(scenario, state, 0.1)


def test_trim_that_does_not_converge_says_so():
    # in air at 30 m/s the lift cannot hold a straight path against gravity
    r = hsuv.trim(hsuv.Model(), pitch=0.4, speed=30.0, thrust="solve", x0=10.0)
    assert not r.converged and not r.success and r.residual_norm > 1e-3
    assert r.message.startswith("did not converge") and "FAILED" in repr(r)


def test_trim_beyond_the_elevator_limit_says_so():
    vehicle = hsuv.presets.torpedo_533()
    vehicle.delta_max = 1e-3
    r = hsuv.trim(hsuv.Model(vehicle), pitch=0.4)
    assert r.converged and not r.within_limits and not r.success
    assert "exceeds delta_max" in r.message


def test_refusals_name_the_argument():
    model = hsuv.Model()
    _, x, u = POINTS["submerged"]
    cases = [
        (dict(pitch=0.4, speed=-1.0), r"speed must be > 0\.0, got -1\.0"),
        (dict(pitch=0.4, speed=float("nan")), "speed must not be NaN"),
        (dict(pitch=0.4, flight_path=0.1), "exactly one of them"),
        (dict(), "exactly one of them"),
        (dict(flight_path=2.0), r"flight_path must be <= 1\.57"),
        (dict(pitch=4.0), r"pitch must be <= 3\.14"),
        (dict(pitch=0.4, thrust="free"), "thrust must be one of 'fixed', 'solve', got 'free'"),
        (dict(pitch=0.4, thrust="solve"), "thrust='solve' needs the speed"),
        (dict(flight_path=0.0, direction=0), "direction must be"),
        (dict(pitch=0.4, tol=0.0), r"tol must be > 0\.0, got 0\.0"),
        (dict(pitch=0.4, max_nfev=0), "max_nfev must be"),
    ]
    for kw, message in cases:
        with pytest.raises(ValueError, match=message):
            hsuv.trim(model, **kw)
    with pytest.raises(TypeError, match="model must be a Model"):
        hsuv.trim("torpedo", pitch=0.4)
    with pytest.raises(ValueError, match="delta_e .* must be given"):
        hsuv.linearize(model, x)
    with pytest.raises(ValueError, match="delta_e must be finite"):
        hsuv.linearize(model, x, float("inf"))
    with pytest.raises(ValueError, match=r"x must have 6 entries"):
        hsuv.linearize(model, x[:5], u)
    with pytest.raises(ValueError, match=r"outputs: 'pitch' is not one of v, alpha"):
        hsuv.linearize(model, x, u, outputs="pitch")
    with pytest.raises(ValueError, match="outputs: 'x0' is not one of v, alpha, omega, theta$"):
        hsuv.linearize(model, x, u, states=["v", "alpha", "omega", "theta"], outputs="x0")
    with pytest.raises(ValueError, match="names a signal twice"):
        hsuv.linearize(model, x, u, outputs=["theta", "theta"])
    _, crossing, uc = POINTS["crossing"]
    with pytest.raises(ValueError, match="'x0' cannot be left out here, it acts on"):
        hsuv.linearize(model, crossing, uc, states=["v", "alpha", "omega", "theta"])
    with pytest.raises(ValueError, match=r"x\[0\] \(v\) must be > 0"):
        hsuv.linearize(model, [0.0, 0, 0, 0, -5, 0], 0.0)
    with pytest.raises(TypeError, match="system must be a Model, a Scenario or a Simulator"):
        hsuv.linearize("torpedo", x, u)
    with pytest.raises(TypeError, match="model must be a Model"):
        hsuv.as_iosystem(object())


def test_import_hsuv_loads_neither_python_control_nor_scipy():
    code = ("import sys, hsuv; print('control' in sys.modules, 'scipy' in sys.modules, "
            "'hsuv.control_design' in sys.modules); from hsuv import trim; print(trim.__module__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False", "False", "hsuv.control_design"]
    assert {"linearize", "trim", "as_iosystem"} <= set(hsuv.__all__)
    with pytest.raises(AttributeError, match="no attribute 'linearise'"):
        hsuv.linearise


def test_missing_python_control_names_the_extra(monkeypatch):
    _, x, u = POINTS["submerged"]
    lin = hsuv.linearize(hsuv.Model(), x, u)
    monkeypatch.setitem(sys.modules, "control", None)  # import control -> ImportError
    with pytest.raises(ImportError, match=r"pip install hsuv\[control\]"):
        lin.to_statespace()
    with pytest.raises(ImportError, match=r"pip install hsuv\[control\]"):
        hsuv.as_iosystem(hsuv.Model())
