"""Open-loop simulation (issue: foundation): the plant under a given elevator input."""
from __future__ import annotations

import math

import numpy as np

from . import _core
from .model import Model, choice
from .trajectory import Trajectory

INTEGRATORS = {"rk4": _core.IntegratorKind.rk4, "dopri5": _core.IntegratorKind.dopri5}
CONTROL_HOLDS = {"auto": _core.ControlHold.auto, "step": _core.ControlHold.step,
                 "continuous": _core.ControlHold.continuous}
OPEN_LOOP_COLUMNS = ("t", "v", "alpha", "omega", "theta", "x0", "y0", "delta_e", "sigma", "phase")


def simulation_options(t_end, integrator="rk4", dt=1e-3, rtol=1e-8, atol=1e-10, t_eval=None,
                       max_step=math.inf, **extra) -> _core.SimulationOptions:
    """SimulationOptions from keyword arguments, validated (ValueError naming the field)."""
    o = _core.SimulationOptions()
    o.integrator = choice(integrator, INTEGRATORS, "integrator")
    o.t_end = _number(t_end, "t_end")
    o.dt = _number(dt, "dt")
    o.rtol = _number(rtol, "rtol")
    o.atol = _number(atol, "atol")
    o.max_step = _number(max_step, "max_step")
    if t_eval is not None:
        te = np.asarray(t_eval, dtype=float)
        if te.ndim != 1:
            raise ValueError("t_eval must be a 1-D sequence of times")
        o.t_eval = te.tolist()
    if "continuous_control" in extra:  # shorthand for control_hold="continuous" / "auto"
        extra.setdefault("control_hold", "continuous" if extra.pop("continuous_control") else "auto")
    for key, value in extra.items():
        if key == "control_hold":
            value = choice(value, CONTROL_HOLDS, "control_hold")
        elif key == "continuous_control" or key.startswith("_") or not hasattr(o, key):
            raise ValueError(f"unknown simulation option {key!r}")
        setattr(o, key, value)
    o.validate()
    return o


def _number(value, field):
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field} must be a number, got {value!r}") from None


def elevator_controller(elevator):
    """The open-loop elevator as a controller: a number [rad], an (n, 2) array of rows
    (t, delta_e) interpolated linearly, or a callable (t, x) -> delta_e (x in the public order;
    the slow path: one Python call per control sample)."""
    if isinstance(elevator, _core.Controller):
        return elevator
    if callable(elevator):
        return _core.ElevatorSchedule.function(lambda t, x: float(elevator(t, x)))
    try:
        arr = np.asarray(elevator, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"elevator must be a number [rad], an (n, 2) table of (t, delta_e) rows or a callable "
                         f"(t, x) -> delta_e; got {elevator!r}") from None
    if arr.ndim == 0:
        if not np.isfinite(arr):
            raise ValueError("elevator must be finite")
        return _core.ElevatorSchedule.constant(float(arr))
    if arr.ndim == 2 and arr.shape[1] == 2 and arr.shape[0] >= 1:
        return _core.ElevatorSchedule.table(arr[:, 0].tolist(), arr[:, 1].tolist())
    raise ValueError(f"elevator must be a number, an (n, 2) table of (t, delta_e) rows or a callable; got shape {arr.shape}")


def simulate(model: Model, x0, t_end: float, elevator=0.0, integrator: str = "rk4", dt: float = 1e-3,
             rtol: float = 1e-8, atol: float = 1e-10, t_eval=None, max_step: float = math.inf,
             control_hold: str | None = None, initial_elevator: float = 0.0, **options) -> Trajectory:
    """Simulate the plant open-loop from the public state x0 to t_end [s].

    The elevator (radians) is a signal of time (and state): by default it is evaluated at every
    stage of the integrator (control_hold="continuous"), so a table or callable is followed
    exactly; control_hold="step" holds it over each step (zero-order hold), control_period=T
    samples it every T seconds. The vehicle's actuator acts on this signal: the elevator starts
    at ``initial_elevator`` [rad] (default 0, neutral; None = at the first value of the signal)
    and follows with the lag ``actuator_tau`` and at most ``delta_rate_max``. A rate limit
    without a lag needs sampled control, so the default hold is then "step" (else "continuous").
    RK4 uses the
    fixed step dt; DOPRI5 adapts its step to rtol/atol (max_step caps it). Both stop their steps
    at the surface events (where sigma has kinks) and report them in ``events``. Output: a row
    per step, or exactly at the times t_eval (dense output). The GIL is released while C++ runs.
    Returns a Trajectory with columns t, v, alpha, omega, theta, x0, y0, delta_e, sigma, phase.
    """
    if not isinstance(model, _core.Model):
        raise ValueError("model must be an hsuv.Model")
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (6,):
        raise ValueError(f"x0 must have 6 entries [v, alpha, omega, theta, x0, y0], got shape {x0.shape}")
    if control_hold is None:
        vehicle = model.vehicle
        rate_limit_alone = math.isfinite(vehicle.delta_rate_max) and not vehicle.actuator_tau > 0.0
        control_hold = "auto" if options.get("control_period", 0.0) > 0.0 else ("step" if rate_limit_alone else "continuous")
    initial = math.nan if initial_elevator is None else _number(initial_elevator, "initial_elevator")
    opts = simulation_options(t_end, integrator, dt, rtol, atol, t_eval, max_step, control_hold=control_hold,
                              initial_elevator=initial, **options)
    sim = _core.Simulator(model, elevator_controller(elevator), _core.ReferenceModel(), _core.Command(),
                          _core.Perturbation(), opts)
    from .closed_loop import _judged

    return _judged(sim.run(x0), model, opts, closed_loop=False, columns=OPEN_LOOP_COLUMNS)
