"""Open-loop simulation (issue: foundation): the plant under a given elevator input."""
from __future__ import annotations

import inspect
import math
import warnings

import numpy as np

from . import _core
from ._validate import InputTypeError, boolean, choice, integer, number, state, vector
from .model import Model
from .trajectory import Trajectory

INTEGRATORS = {"rk4": _core.IntegratorKind.rk4, "dopri5": _core.IntegratorKind.dopri5,
               "dop853": _core.IntegratorKind.dop853}
CONTROL_HOLDS = {"auto": _core.ControlHold.auto, "step": _core.ControlHold.step,
                 "continuous": _core.ControlHold.continuous}
NUMBER_OPTIONS = ("control_period", "v_min", "omega_max", "event_tol")
INTEGER_OPTIONS = {"max_steps": 2**63 - 1, "max_log_rows": 2**63 - 1}  # C++ long
_OPTIONS = _core.SimulationOptions()  # the defaults of the C++ struct (never restated here)
OPEN_LOOP_COLUMNS = ("t", "v", "alpha", "omega", "theta", "x0", "y0", "delta_e", "sigma", "regime")


def simulation_options(t_end, integrator=_OPTIONS.integrator.name, dt=_OPTIONS.dt, rtol=_OPTIONS.rtol,
                       atol=_OPTIONS.atol, t_eval=None, max_step=_OPTIONS.max_step, **extra) -> _core.SimulationOptions:
    """SimulationOptions from keyword arguments, validated (ValueError naming the field)."""
    o = _core.SimulationOptions()
    o.integrator = choice(integrator, INTEGRATORS, "integrator")
    o.t_end = number(t_end, "t_end", lo=0.0, lo_open=True)
    o.dt = number(dt, "dt", lo=0.0, lo_open=True)
    o.rtol = number(rtol, "rtol", lo=0.0, lo_open=True)
    o.atol = number(atol, "atol", lo=0.0, lo_open=True)
    o.max_step = number(max_step, "max_step", lo=0.0, lo_open=True, finite=False)
    if t_eval is not None:
        o.t_eval = vector(np.ravel(t_eval) if isinstance(t_eval, np.ndarray) else t_eval, "t_eval").tolist()
    if "continuous_control" in extra:  # shorthand for control_hold="continuous" / "auto"
        extra.setdefault("control_hold", "continuous" if boolean(extra.pop("continuous_control"),
                                                                 "continuous_control") else "auto")
    for key, value in extra.items():
        if key == "control_hold":
            value = choice(value, CONTROL_HOLDS, "control_hold")
        elif key in INTEGER_OPTIONS:
            value = integer(value, key, lo=1, hi=INTEGER_OPTIONS[key])
        elif key in NUMBER_OPTIONS:
            value = number(value, key, finite=False)
        elif key == "initial_elevator":  # NaN: start at the first value of the command
            value = value if isinstance(value, float) and math.isnan(value) else number(value, key)
        else:
            raise ValueError(f"unknown simulation option {key!r}; options are control_hold, continuous_control, "
                             f"initial_elevator, {', '.join(NUMBER_OPTIONS + tuple(INTEGER_OPTIONS))}")
        setattr(o, key, value)
    o.validate()
    return o


def _positional_arity(fn) -> int:
    """How many positional arguments a callable takes: 1 (t) or 2 (t, x); TypeError otherwise."""
    if isinstance(fn, np.ufunc):  # np.sin: its signature also lists out=
        return fn.nin
    try:
        params = list(inspect.signature(fn).parameters.values())
    except (TypeError, ValueError):  # no signature (some builtins): the documented (t, x)
        return 2
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    required = [p for p in positional if p.default is p.empty]
    if any(p.kind == p.VAR_POSITIONAL for p in params) or len(required) <= 2 <= len(positional):
        return 2
    if len(required) <= 1 <= len(positional):
        return 1
    raise TypeError(f"elevator callable must take (t) or (t, x), got the signature {inspect.signature(fn)}")


def renamed_argument(options: dict, old: str, new: str, value):
    """The value of an argument given by its old name (a DeprecationWarning) or its new one."""
    if old not in options:
        return value
    if value is not None:
        raise TypeError(f"give {new}= (the new name of {old}=), not both")
    warnings.warn(f"the argument {old}= is now {new}=", DeprecationWarning, stacklevel=3)
    return options.pop(old)


def as_initial_state(initial_state) -> np.ndarray:
    if initial_state is None:
        raise TypeError("give the initial state: initial_state=[v, alpha, omega, theta, x0, y0]")
    return state(initial_state, "initial_state")


def elevator_controller(elevator):
    """The open-loop elevator as a controller: a number [rad], an (n, 2) array of rows
    (t, delta_e) interpolated linearly, or a callable t -> delta_e or (t, x) -> delta_e (x in
    the public order; told apart by its signature, once; the slow path: one Python call per
    control sample)."""
    if isinstance(elevator, _core.Controller):
        return elevator
    if callable(elevator):
        if _positional_arity(elevator) == 1:
            return _core.ElevatorSchedule.function(lambda t, x: float(elevator(t)))
        return _core.ElevatorSchedule.function(lambda t, x: float(elevator(t, x)))
    if isinstance(elevator, (str, bytes)) or np.isscalar(elevator) or elevator is None:
        return _core.ElevatorSchedule.constant(number(elevator, "elevator"))
    try:
        arr = np.asarray(elevator, dtype=float)
    except (TypeError, ValueError):
        raise InputTypeError(f"elevator must be a number [rad], an (n, 2) table of (t, delta_e) rows or a "
                             f"callable (t, x) -> delta_e; got {elevator!r}") from None
    if arr.ndim == 0:
        return _core.ElevatorSchedule.constant(number(float(arr), "elevator"))
    if not np.all(np.isfinite(arr)):
        raise ValueError("elevator table must be finite")
    if arr.ndim == 2 and arr.shape[1] == 2 and arr.shape[0] >= 1:
        return _core.ElevatorSchedule.table(arr[:, 0].tolist(), arr[:, 1].tolist())
    raise ValueError(f"elevator must be a number, an (n, 2) table of (t, delta_e) rows or a callable; got shape {arr.shape}")


def simulate(model: Model, initial_state=None, t_end: float | None = None, elevator=0.0,
             integrator: str = _OPTIONS.integrator.name, dt: float = _OPTIONS.dt, rtol: float = _OPTIONS.rtol,
             atol: float = _OPTIONS.atol, t_eval=None, max_step: float = _OPTIONS.max_step,
             control_hold: str | None = None, initial_elevator: float = 0.0, **options) -> Trajectory:
    """Simulate the plant open-loop from the public state ``initial_state`` = [v, alpha,
    omega, theta, x0, y0] (``x0=`` is its old name) to t_end [s].

    The elevator (radians) is a signal of time (and state): by default it is evaluated at every
    stage of the integrator (control_hold="continuous"), so a table or callable is followed
    exactly; control_hold="step" holds it over each step (zero-order hold), control_period=T
    samples it every T seconds. The vehicle's actuator acts on this signal: the elevator starts
    at ``initial_elevator`` [rad] (default 0, neutral; None = at the first value of the signal)
    and follows with the lag ``actuator_tau`` and at most ``delta_rate_max``. A rate limit
    without a lag needs sampled control, so the default hold is then "step" (else "continuous").
    RK4 uses the
    fixed step dt; DOPRI5 and DOP853 adapt their step to rtol/atol (max_step caps it). All stop their steps
    at the surface events (where sigma has kinks) and report them in ``events``. Output: a row
    per step, or exactly at the times t_eval (dense output). The GIL is released while C++ runs.
    Returns a Trajectory with columns t, v, alpha, omega, theta, x0, y0, delta_e, sigma, regime.
    """
    if not isinstance(model, _core.Model):
        raise InputTypeError(f"model must be an hsuv.Model, got {type(model).__name__}")
    x0 = as_initial_state(renamed_argument(options, "x0", "initial_state", initial_state))
    if t_end is None:
        raise TypeError("give t_end [s]")
    if control_hold is None:
        vehicle = model.vehicle
        rate_limit_alone = math.isfinite(vehicle.delta_rate_max) and not vehicle.actuator_tau > 0.0
        periodic = "control_period" in options and number(options["control_period"], "control_period") > 0.0
        control_hold = "auto" if periodic else ("step" if rate_limit_alone else "continuous")
    initial = math.nan if initial_elevator is None else number(initial_elevator, "initial_elevator")
    opts = simulation_options(t_end, integrator, dt, rtol, atol, t_eval, max_step, control_hold=control_hold,
                              initial_elevator=initial, **options)
    sim = _core.Simulator(model, elevator_controller(elevator), _core.ReferenceModel(), _core.Command(),
                          _core.Perturbation(), opts)
    from .closed_loop import _judged

    return _judged(sim.run(x0), model, opts, closed_loop=False, columns=OPEN_LOOP_COLUMNS)
