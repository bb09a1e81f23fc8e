"""Linear analysis for control design: exact linearisations at any state, trim (operating
points) and the model as a python-control system.

``linearize(model, x, delta_e)`` gives A, B, C, D with named states, inputs and outputs from the
exact Jacobians of ``Model.linearize`` (automatic differentiation of the same equations the
simulator integrates); ``linearize(simulator_or_scenario, state)`` the same for the closed loop
(input: the command theta_c). ``trim(model, ...)`` finds straight-line operating points;
``as_iosystem(model)`` wraps the right-hand side as a ``control.NonlinearIOSystem``.

SI units and radians throughout (docs/control-design.md). python-control is an optional extra
(``pip install hsuv[control]``), imported only by ``to_statespace`` and ``as_iosystem``; scipy
(for ``trim``) is imported when ``trim`` runs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence, Tuple

import numpy as np

from . import _core
from ._validate import InputTypeError, integer, number, shown, state as _state_arg, vector

__all__ = ["STATES", "UNITS", "Linearization", "TrimResult", "linearize", "trim", "as_iosystem"]

STATES: Tuple[str, ...] = ("v", "alpha", "omega", "theta", "x0", "y0")
"""The plant's public state, in order: speed, angle of attack, pitch rate, pitch (from the
vertical x0 axis), height of the centre of buoyancy, horizontal position."""

UNITS = {"v": "m/s", "alpha": "rad", "omega": "rad/s", "theta": "rad", "x0": "m", "y0": "m",
         "delta_e": "rad", "theta_c": "rad", "z1r": "rad", "z2r": "rad/s"}
"""SI units of the named signals (controller states carry their law's own units)."""

_REGIMES = ("submerged", "crossing", "air")


def _require_control():
    try:
        import control
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise ImportError("python-control is needed for this (state-space and I/O systems): "
                          "install the extra with `pip install hsuv[control]` (or `pip install control`)") from None
    return control


def _regime(model, x) -> Tuple[str, float]:
    sigma = float(model.wetted_fraction(x))
    return ("submerged" if sigma >= 1.0 else "air" if sigma <= 0.0 else "crossing"), sigma


def _names(value, field_name: str, allowed: Sequence[str]) -> Tuple[str, ...]:
    """A name or a sequence of distinct names out of ``allowed``."""
    items = [value] if isinstance(value, str) else value
    if isinstance(items, (bytes, dict)) or not hasattr(items, "__iter__"):
        raise InputTypeError(f"{field_name} must be a name or a list of names out of {', '.join(allowed)}; "
                             f"got {shown(value)}")
    items = list(items)
    for name in items:
        if not isinstance(name, str):
            raise InputTypeError(f"{field_name} must hold names (strings), got {shown(name)}")
        if name not in allowed:
            raise ValueError(f"{field_name}: {name!r} is not one of {', '.join(allowed)}")
    if not items:
        raise ValueError(f"{field_name} must name at least one of {', '.join(allowed)}")
    if len(set(items)) != len(items):
        raise ValueError(f"{field_name} names a signal twice: {items}")
    return tuple(items)


# --------------------------------------------------------------------------------------------
# Linearisation


@dataclass(frozen=True, eq=False)
class Linearization:
    """``x_dot = A dx + B du``, ``y = C dx + D du`` about an operating point (deviations from it).

    ``states``, ``inputs``, ``outputs`` name the rows and columns (SI units and radians:
    ``UNITS``); ``x``, ``u``, ``t`` are the point (``u`` of a closed loop given as a bare
    Simulator is NaN: its command is not exposed), ``x_dot`` the rates there (zero on the
    dynamic rows at a trim point; the positions always move); ``x`` and ``x_dot`` are the full
    state whichever states A keeps; ``regime`` and ``sigma`` where the
    hull is. ``delta_e`` is the elevator at the point; for a closed loop ``saturated`` says the
    law's command is at the limit (the elevator does not respond there, so B's path through
    the law is cut). The Jacobians are exact (automatic differentiation), not finite
    differences.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: Tuple[str, ...]
    inputs: Tuple[str, ...]
    outputs: Tuple[str, ...]
    x: np.ndarray
    u: np.ndarray
    t: float
    x_dot: np.ndarray
    regime: str
    sigma: float
    delta_e: float
    saturated: bool = False
    closed_loop: bool = False

    def poles(self) -> np.ndarray:
        """The eigenvalues of A [1/s], sorted by real part (largest first)."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((-ev.imag, -ev.real))]

    def to_statespace(self, name: Optional[str] = None):
        """The python-control ``StateSpace`` with these matrices and names (needs the
        ``control`` extra)."""
        control = _require_control()
        kw = {} if name is None else {"name": name}
        return control.ss(self.A, self.B, self.C, self.D, states=list(self.states), inputs=list(self.inputs),
                          outputs=list(self.outputs), **kw)

    def __repr__(self):
        kind = "closed loop" if self.closed_loop else "plant"
        return (f"Linearization({kind}, {self.regime}, sigma={self.sigma:g}, states={list(self.states)}, "
                f"inputs={list(self.inputs)}, outputs={list(self.outputs)})")


def _select(A, B, all_states, states, outputs):
    """Keep ``states`` (dropping a state that acts on a kept one is refused) and form C, D."""
    keep = [all_states.index(s) for s in states]
    drop = [i for i in range(len(all_states)) if i not in keep]
    for j in drop:
        acting = [all_states[i] for i in keep if A[i, j] != 0.0]
        if acting:
            raise ValueError(f"states: {all_states[j]!r} cannot be left out here, it acts on "
                             f"{', '.join(acting)} (d {acting[0]}_dot / d {all_states[j]} = {A[all_states.index(acting[0]), j]:.6g}); "
                             "keep it")
    A = A[np.ix_(keep, keep)]
    B = B[keep]
    C = np.zeros((len(outputs), len(states)))
    for r, name in enumerate(outputs):
        C[r, states.index(name)] = 1.0
    D = np.zeros((len(outputs), B.shape[1]))
    return A, B, C, D


def linearize(system, x, delta_e=None, t: float = 0.0, *, states=None, outputs=None) -> Linearization:
    """Exact linearisation at any state: in the water, in the crossing or in the air.

    Parameters
    ----------
    system : Model
        The plant: ``x`` is ``[v, alpha, omega, theta, x0, y0]`` (m/s, rad, rad/s, rad, m, m) and
        ``delta_e`` the elevator [rad], the one input. The point need not be an equilibrium
        (``x_dot`` holds the rates there); ``trim`` finds one.
        Or a ``Scenario`` or a ``hsuv._core.Simulator``: the closed loop with its law, reference
        model and perturbation; ``x`` is the closed-loop state ``[v, alpha, omega, theta, x0, y0,
        z1r, z2r, controller states...]``, the input the command ``theta_c``, and ``delta_e``
        must be left out (the law sets it).
    t : time [s] (the thrust profile, tables and perturbations are read at t).
    states : the states to keep (default all). A state may be left out only where it does not
        act on the kept ones: ``y0`` never does, ``x0`` does in the crossing (the wetted
        fraction depends on it); leaving out a state that acts is refused.
    outputs : the measured states (default: all kept states, C = identity), e.g. ``"theta"``
        for the pitch alone.
    """
    t = number(t, "t")
    if isinstance(system, _core.Model):
        if delta_e is None:
            raise ValueError("delta_e (the elevator at the point, rad) must be given to linearise the plant")
        delta_e = number(delta_e, "delta_e")
        xv = _state_arg(x, "x")
        A, b = system.linearize(t, xv, delta_e)
        x_dot = np.asarray(system.derivatives(t, xv, delta_e), dtype=float)
        all_states, inputs, u, saturated, closed = STATES, ("delta_e",), np.array([delta_e]), False, False
        B = np.asarray(b, dtype=float).reshape(-1, 1)
        elevator = delta_e
    else:
        sim, command = _simulator_of(system)
        if delta_e is not None:
            raise ValueError("delta_e: the closed loop's elevator follows its law; leave delta_e out "
                             "(the input is the command theta_c)")
        xv = vector(x, "x")  # the closed-loop state; its size is checked by the simulator
        lin = sim.linearize(t, xv)
        A, B = np.asarray(lin.A, dtype=float), np.asarray(lin.B, dtype=float).reshape(-1, 1)
        x_dot = np.asarray(lin.state_dot, dtype=float)
        all_states, inputs, saturated, closed = tuple(lin.states), ("theta_c",), bool(lin.saturated), True
        # the command at t (a bare Simulator does not expose its command: NaN there)
        u = np.array([command.value(t) if command is not None else float("nan")])
        elevator = float(lin.delta_e)
        system = sim.plant
    kept = all_states if states is None else _names(states, "states", all_states)
    outs = kept if outputs is None else _names(outputs, "outputs", kept)
    A2, B2, C, D = _select(np.array(A, dtype=float), B, list(all_states), list(kept), list(outs))
    regime, sigma = _regime(system, xv[:6])
    return Linearization(A=A2, B=B2, C=C, D=D, states=kept, inputs=inputs, outputs=outs, x=np.array(xv, dtype=float),
                         u=u, t=t, x_dot=x_dot, regime=regime, sigma=sigma, delta_e=elevator, saturated=saturated,
                         closed_loop=closed)


def _simulator_of(system):
    if isinstance(system, _core.Simulator):
        return system, None
    from .scenario import Scenario

    if isinstance(system, Scenario):
        cfg = system.config
        cfg.validate()
        return _core.make_simulator(cfg), cfg.command
    raise InputTypeError(f"system must be a Model, a Scenario or a Simulator, got {shown(system)}")


# --------------------------------------------------------------------------------------------
# Trim


@dataclass(frozen=True, eq=False)
class TrimResult:
    """An operating point of a straight run (omega = 0).

    ``x`` the state ``[v, alpha, omega, theta, x0, y0]``, ``delta_e`` the elevator [rad],
    ``thrust`` [N] (solved, or the model's at t), ``flight_path`` the climb angle of the velocity
    above the horizontal [rad]; ``x_dot`` the rates at the point and ``residual`` the rates that
    were to vanish (max abs: ``residual_norm``); ``held_free`` the rates that were not required
    to vanish (the positions always; ``v`` when the speed is given and the thrust fixed);
    ``converged`` whether the solve met ``tol``; ``within_limits`` whether |delta_e| <=
    delta_max; ``success`` both; ``message`` says which failed. ``model`` is the model the point
    is an operating point of (a copy with the solved constant thrust when ``thrust="solve"``).
    """

    x: np.ndarray
    delta_e: float
    thrust: float
    t: float
    flight_path: float
    x_dot: np.ndarray
    residual: np.ndarray
    residual_names: Tuple[str, ...]
    held_free: Tuple[str, ...]
    solved_for: Tuple[str, ...]
    converged: bool
    within_limits: bool
    regime: str
    sigma: float
    message: str
    nfev: int
    model: object = field(repr=False)

    @property
    def success(self) -> bool:
        return self.converged and self.within_limits

    @property
    def residual_norm(self) -> float:
        return float(np.max(np.abs(self.residual)))

    def linearize(self, *, states=None, outputs=None) -> Linearization:
        """The linearisation at this point (of ``self.model``)."""
        return linearize(self.model, self.x, self.delta_e, self.t, states=states, outputs=outputs)

    def __repr__(self):
        v, a, _, th = self.x[:4]
        return (f"TrimResult({'success' if self.success else 'FAILED'}: v={v:.6g} m/s, alpha={a:.6g} rad, "
                f"theta={th:.6g} rad, delta_e={self.delta_e:.6g} rad, thrust={self.thrust:.6g} N, "
                f"residual={self.residual_norm:.3g}, held free: {', '.join(self.held_free)}; {self.message})")


_THRUST_MODES = ("fixed", "solve")


def _with_thrust(model, thrust: float):
    vehicle = model.vehicle
    vehicle.thrust = _core.Thrust.constant(thrust)
    return _core.Model(vehicle, model.environment, model.options)


def trim(model, *, speed=None, pitch=None, flight_path=None, direction: int = 1, x0=None, y0: float = 0.0,
         t: float = 0.0, thrust: str = "fixed", tol: float = 1e-9, max_nfev: int = 200) -> TrimResult:
    """A straight-line operating point: omega = 0 and the rates of alpha and omega zero (so the
    attitude and the pitch rate stay), and the speed rate too unless it is held free.

    Give the path by ``pitch`` (theta [rad], from the vertical x0 axis) or by ``flight_path``
    (the climb angle of the velocity above the horizontal [rad], in [-pi/2, pi/2]; ``direction``
    +1 travels towards +y0, -1 towards -y0), not both. Then:

    - ``speed`` not given, ``thrust="fixed"``: the speed, the angle of attack (or the pitch)
      and the elevator are solved so that all three rates vanish: the equilibrium the model's
      thrust reaches.
    - ``speed`` given, ``thrust="fixed"``: the elevator and the angle of attack (or the pitch)
      are solved; the fixed thrust cannot also hold the speed, so the speed rate is held free
      and reported (``x_dot[0]``, ``held_free``).
    - ``speed`` given, ``thrust="solve"``: the thrust is solved too, so that the speed rate
      vanishes; ``model`` is then a copy with that constant thrust.

    ``x0`` is the height of the centre of buoyancy (default one length below the surface: fully
    submerged at any attitude), ``y0`` the horizontal position, ``t`` the time at which the
    thrust profile is read. In the crossing the wetted fraction moves with x0, so a point there
    holds only for an instant. The solve is Newton-like (scipy's least_squares with the exact
    Jacobian); it converged when the largest residual rate is at most ``tol`` (SI units).
    """
    if not isinstance(model, _core.Model):
        raise InputTypeError(f"model must be a Model, got {shown(model)}")
    t = number(t, "t")
    tol = number(tol, "tol", lo=0.0, lo_open=True)
    max_nfev = integer(max_nfev, "max_nfev", lo=1)
    if (pitch is None) == (flight_path is None):
        raise ValueError("trim: give the path by pitch or by flight_path (exactly one of them)")
    if not isinstance(thrust, str) or thrust not in _THRUST_MODES:
        raise ValueError(f"thrust must be one of {', '.join(map(repr, _THRUST_MODES))}, got {shown(thrust)}")
    if speed is not None:
        speed = number(speed, "speed", lo=0.0, lo_open=True)
    elif thrust == "solve":
        raise ValueError("thrust='solve' needs the speed: give speed (m/s), or keep thrust='fixed' to solve the "
                         "speed the model's thrust reaches")
    if pitch is not None:
        pitch = number(pitch, "pitch", lo=-math.pi, hi=math.pi)
    else:
        flight_path = number(flight_path, "flight_path", lo=-math.pi / 2, hi=math.pi / 2)
    if direction not in (1, -1) or isinstance(direction, bool):
        raise ValueError(f"direction must be +1 (towards +y0) or -1 (towards -y0), got {shown(direction)}")
    env, veh = model.environment, model.vehicle
    x0 = env.x_s - veh.L if x0 is None else number(x0, "x0")
    y0 = number(y0, "y0")

    # The unknowns z, in this order: [v], alpha or theta, delta_e, [thrust].
    solve_v, solve_thrust = speed is None, thrust == "solve"
    path = None if flight_path is None else direction * (math.pi / 2 - flight_path)  # theta - alpha
    thrust_now = float(veh.thrust.value(t))
    if solve_thrust:
        # x_dot is affine in the thrust (it enters F_x alone): two models give its column exactly.
        step = max(1.0, abs(thrust_now))
        base, shifted = _with_thrust(model, thrust_now), _with_thrust(model, thrust_now + step)
    rows = [1, 2] if (speed is not None and not solve_thrust) else [0, 1, 2]
    held = (("v",) if 0 not in rows else ()) + ("x0", "y0")

    def unpack(z):
        i = 0
        v = z[i] if solve_v else speed
        i += solve_v
        if pitch is not None:
            alpha, theta = z[i], pitch
        else:
            theta = z[i]
            alpha = theta - path
        delta = z[i + 1]
        T = z[i + 2] if solve_thrust else thrust_now
        return np.array([v, alpha, 0.0, theta, x0, y0]), delta, T

    def rates(z):
        xs, delta, T = unpack(z)
        if not solve_thrust:
            return model.derivatives(t, xs, delta), xs, delta, T, None
        d0 = base.derivatives(t, xs, delta)
        column = (shifted.derivatives(t, xs, delta) - d0) / step
        return d0 + (T - thrust_now) * column, xs, delta, T, column

    def residual(z):
        return rates(z)[0][rows]

    def jacobian(z):
        _, xs, delta, T, column = rates(z)
        m = base if solve_thrust else model
        A, b = m.linearize(t, xs, delta)
        cols = []
        if solve_v:
            cols.append(A[:, 0])
        cols.append(A[:, 1] if pitch is not None else A[:, 3] + A[:, 1])  # alpha = theta - path
        cols.append(np.asarray(b))
        if solve_thrust:
            cols.append(column)
        return np.column_stack(cols)[rows]

    # First guess: straight, no incidence, the speed at which the thrust balances the axial drag.
    theta_guess = pitch if pitch is not None else path
    rho = float(model.medium(model.immersion(x0, theta_guess)).rho)
    v_guess = speed if speed is not None else math.sqrt(max(2.0 * thrust_now / (rho * veh.S * veh.Cx), 1.0))
    z0 = ([v_guess] if solve_v else []) + [0.0 if pitch is not None else theta_guess, 0.0] + \
         ([thrust_now] if solve_thrust else [])
    # alpha within +-90 degrees (the vehicle moves forwards); the pitch may wind once either way
    angle = math.pi / 2 if pitch is not None else 2 * math.pi
    lower = ([1e-3] if solve_v else []) + [-angle, -math.pi] + ([-np.inf] if solve_thrust else [])
    upper = ([np.inf] if solve_v else []) + [angle, math.pi] + ([np.inf] if solve_thrust else [])

    from scipy.optimize import least_squares

    try:
        sol = least_squares(residual, np.array(z0, dtype=float), jac=jacobian, bounds=(lower, upper), method="trf",
                            xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=max_nfev, x_scale="jac")
        z, nfev, solver_message = sol.x, int(sol.nfev), sol.message
    except ValueError as exc:  # the model refused a state the search reached (v = 0, non-finite)
        z, nfev, solver_message = np.array(z0, dtype=float), 0, f"the search left the model's domain ({exc})"

    xs, delta, T = unpack(z)
    result_model = model if not solve_thrust else _with_thrust(model, float(T))
    try:
        x_dot = np.asarray(result_model.derivatives(t, xs, delta), dtype=float)
    except ValueError as exc:
        x_dot = np.full(6, np.nan)
        solver_message = f"{solver_message}; the point is outside the model's domain ({exc})"
    res = x_dot[rows]
    converged = bool(np.all(np.isfinite(res)) and np.max(np.abs(res)) <= tol)
    within = bool(abs(delta) <= veh.delta_max)
    regime, sigma = _regime(model, xs)
    names = tuple(f"{STATES[i]}_dot" for i in rows)
    if not converged:
        worst = names[int(np.nanargmax(np.abs(res)))] if np.any(np.isfinite(res)) else names[0]
        message = (f"did not converge: max |residual| = {np.nanmax(np.abs(res)):.3g} > tol = {tol:g} ({worst}); "
                   f"no straight run of this kind here? ({solver_message})")
    elif not within:
        message = f"converged, but |delta_e| = {abs(delta):.6g} rad exceeds delta_max = {veh.delta_max:.6g} rad"
    else:
        message = "converged"
    if regime == "crossing":
        message += "; in the crossing the wetted fraction changes as x0 moves: the point holds for an instant"
    gamma = math.asin(max(-1.0, min(1.0, math.cos(xs[3] - xs[1]))))
    solved = (("v",) if solve_v else ()) + (("alpha",) if pitch is not None else ("theta",)) + ("delta_e",) + \
             (("thrust",) if solve_thrust else ())
    return TrimResult(x=xs, delta_e=float(delta), thrust=float(T), t=t, flight_path=gamma, x_dot=x_dot, residual=res,
                      residual_names=names, held_free=held, solved_for=solved, converged=converged,
                      within_limits=within, regime=regime, sigma=sigma, message=message, nfev=nfev,
                      model=result_model)


# --------------------------------------------------------------------------------------------
# python-control


def as_iosystem(model, *, outputs=None, name: str = "hsuv"):
    """The plant as a python-control ``NonlinearIOSystem``: states ``v, alpha, omega, theta,
    x0, y0`` (SI, radians), input ``delta_e`` [rad], outputs the chosen states (default all).

    The right-hand side is ``model.derivatives`` (stateless: the regime is read from the state,
    so the switch exit model's velocity jump is not applied, and python-control's integrator
    does not locate the surface kinks; ``hsuv.simulate`` does both). ``control.linearize`` of it
    differentiates numerically; ``hsuv.linearize`` is the exact reference.
    """
    control = _require_control()
    if not isinstance(model, _core.Model):
        raise InputTypeError(f"model must be a Model, got {shown(model)}")
    outs = STATES if outputs is None else _names(outputs, "outputs", STATES)
    index = [STATES.index(s) for s in outs]

    def updfcn(t, x, u, params):
        return model.derivatives(float(t), np.asarray(x, dtype=float), float(np.ravel(u)[0]))

    def outfcn(t, x, u, params):
        return np.asarray(x, dtype=float)[index]

    return control.nlsys(updfcn, outfcn, states=list(STATES), inputs=["delta_e"], outputs=list(outs), name=name)
