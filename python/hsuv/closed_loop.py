"""Closed-loop simulation: plant + reference model (eq. 5) + controller + actuator, integrated
together in C++ with the GIL released."""
from __future__ import annotations

import math

import numpy as np

from . import _core
from .controllers import as_controller
from ._validate import InputTypeError, boolean, number, state, vector
from .model import Model
from .simulate import as_initial_state, renamed_argument, simulation_options
from .trajectory import Trajectory

# The defaults of the keyword arguments below are those of the C++ structs (never restated here).
_REFERENCE = _core.ReferenceModel()
_COMMAND = _core.Command()
_PERTURBATION = _core.Perturbation()
_OPTIONS = _core.SimulationOptions()


def _degrees(x: float) -> float:
    """A C++ default in radians as the degrees of a signature (5.0, not 5.000000000000001)."""
    d = float(f"{math.degrees(x):.12g}")
    return d if math.radians(d) == x else math.degrees(x)


def reference_model(k1: float = _REFERENCE.k1, k2: float = _REFERENCE.k2, wn: float | None = None,
                    zeta: float | None = None) -> _core.ReferenceModel:
    """The unity-DC-gain reference model of eq. (5): z2r_dot = -k1 z1r - k2 z2r + k1 theta_c.

    Defaults k1 = 1, k2 = 0.3 are the paper's a1 = -1, a2 = -0.3 read as k1 = |a1|, k2 = |a2| (as
    printed, A = [[0, 1], [-a1, -a2]] with those values is unstable, pole +1.16; docs/errata.md).
    Or give wn [rad/s] and zeta."""
    if (wn is None) != (zeta is None):
        raise ValueError("reference model: give both wn and zeta, or neither")
    if wn is not None:
        return _core.ReferenceModel.from_wn_zeta(number(wn, "wn"), number(zeta, "zeta"))
    return _core.ReferenceModel(number(k1, "k1"), number(k2, "k2"))


def command(kind: str = _COMMAND.kind.name, amplitude_deg: float = _degrees(_COMMAND.amplitude),
            frequency: float = _COMMAND.frequency, t0: float = _COMMAND.t0, duration: float = _COMMAND.duration,
            offset_deg: float = _degrees(_COMMAND.offset), times=None, values_deg=None, function=None) -> _core.Command:
    """The pitch command theta_c(t). Amplitudes in DEGREES at this user-facing edge; the C++
    command is in radians. kinds: "sine" (A sin(2 pi F t), F in Hz), "step", "smooth_step"
    (quintic over `duration`), "table" (times [s], values_deg), "function" (callable t -> rad)."""
    A = math.radians(number(amplitude_deg, "command amplitude_deg"))
    off = math.radians(number(offset_deg, "command offset_deg"))
    if kind == "sine":
        return _core.Command.sine(A, number(frequency, "command frequency"), off)
    if kind == "step":
        return _core.Command.step(A, number(t0, "command t0"), off)
    if kind == "smooth_step":
        return _core.Command.smooth_step(A, number(t0, "command t0"), number(duration, "command duration"), off)
    if kind == "table":
        if times is None or values_deg is None:
            raise ValueError("command table needs times and values_deg")
        times, values_deg = vector(times, "command times"), vector(values_deg, "command values_deg")
        return _core.Command.table(times.tolist(), (np.radians(values_deg) + off).tolist())
    if kind == "function":
        if not callable(function):
            raise ValueError("command function must be callable t -> theta_c [rad]")
        return _core.Command.from_function(lambda t: float(function(t)))
    raise ValueError(f"command.type must be 'sine', 'step', 'smooth_step', 'table' or 'function', got {kind!r}")


def perturbation(delta_f3=_PERTURBATION.delta_f3, delta_g3=_PERTURBATION.delta_g3, delta_k3=None,
                 phi_amplitude=_PERTURBATION.phi_amplitude, phi_omega=_PERTURBATION.phi_omega,
                 phi_scale=tuple(_PERTURBATION.phi_scale.tolist()), phi_weights=tuple(_PERTURBATION.phi_weights.tolist()),
                 density_scaled=_PERTURBATION.density_scaled, moment_bias=_PERTURBATION.moment_bias,
                 moment_amplitude=_PERTURBATION.moment_amplitude, moment_frequency=_PERTURBATION.moment_frequency,
                 moment=None) -> _core.Perturbation:
    """Plant-only pitch perturbation (eq. 10):
    omega_dot += r(sigma) [Delta f3 + Delta g3 delta_e + sum Delta k3j d_j + phi(t) dbar], M_z += M_d(t),
    with r = rho(sigma)/rho_water if density_scaled else 1: every term is a hydrodynamic error and
    vanishes with the fluid in air (M_d, an external moment, is not scaled).
    delta_f3 / delta_g3 may be numbers or callables of t; moment a callable t -> N m."""
    p = _core.Perturbation()
    if callable(delta_f3):
        p.set_delta_f3_function(lambda t: float(delta_f3(t)))
    else:
        p.delta_f3 = number(delta_f3, "delta_f3")
    if callable(delta_g3):
        p.set_delta_g3_function(lambda t: float(delta_g3(t)))
    else:
        p.delta_g3 = number(delta_g3, "delta_g3")
    if delta_k3 is not None:
        p.delta_k3 = vector(delta_k3, "delta_k3", 5)
    p.phi_amplitude, p.phi_omega = number(phi_amplitude, "phi_amplitude"), number(phi_omega, "phi_omega")
    p.phi_scale = vector(phi_scale, "phi_scale", 5)
    p.phi_weights = vector(phi_weights, "phi_weights", 5)
    p.density_scaled = boolean(density_scaled, "density_scaled")
    p.moment_bias = number(moment_bias, "moment_bias")
    p.moment_amplitude = number(moment_amplitude, "moment_amplitude")
    p.moment_frequency = number(moment_frequency, "moment_frequency")
    if moment is not None:
        if not callable(moment):
            raise ValueError("perturbation moment must be callable t -> M_d [N m]")
        p.set_moment_function(lambda t: float(moment(t)))
    p.validate()
    return p


def simulate_closed_loop(plant: Model, controller, initial_state=None, t_end: float | None = None, reference=None,
                         command=None, perturbation=None, integrator: str = _OPTIONS.integrator.name,
                         dt: float = _OPTIONS.dt, rtol: float = _OPTIONS.rtol, atol: float = _OPTIONS.atol, t_eval=None,
                         max_step: float = _OPTIONS.max_step,
                         controller_initial=None, **options) -> Trajectory:
    """Closed-loop run from the public state ``initial_state`` = [v, alpha, omega, theta, x0, y0].

    ``reference``, ``command`` and ``perturbation`` default to reference_model(), command() and
    none (the old names ``x0=``, ``command_=`` and ``perturbation_=`` still work, with a
    DeprecationWarning). The reference model starts at (theta(0), omega(0)); the elevator
    command is sampled at every integrator step (or every `control_period` s) and held, then
    saturated at delta_max, rate-limited and lagged by the actuator of the plant's
    VehicleParams. Options: control_period, continuous_control, v_min, omega_max, max_steps,
    event_tol. Log columns: t, v, alpha, omega, theta, x0, y0, theta_c, z1r, z2r, e1, e2, s,
    delta_e, delta_e_cmd, sigma, regime, lyapunov, and the controller states (phihat_j, ...)."""
    if not isinstance(plant, _core.Model):
        raise InputTypeError(f"plant must be an hsuv.Model, got {type(plant).__name__}")
    x0 = as_initial_state(renamed_argument(options, "x0", "initial_state", initial_state))
    command = renamed_argument(options, "command_", "command", command)
    perturbation = renamed_argument(options, "perturbation_", "perturbation", perturbation)
    if t_end is None:
        raise TypeError("give t_end [s]")
    for name, value, kind in (("reference", reference, _core.ReferenceModel), ("command", command, _core.Command),
                              ("perturbation", perturbation, _core.Perturbation)):
        if value is not None and not isinstance(value, kind):
            raise InputTypeError(f"{name} must be a {kind.__name__} (see hsuv.{name}), got {type(value).__name__}")
    opts = simulation_options(t_end, integrator, dt, rtol, atol, t_eval, max_step, **options)
    law = as_controller(controller)
    sim = _core.Simulator(plant, law, reference if reference is not None else reference_model(),
                          command if command is not None else _default_command(),
                          perturbation if perturbation is not None else _core.Perturbation(), opts)
    xc0 = None if controller_initial is None else vector(controller_initial, "controller_initial")
    return _judged(sim.run(x0, xc0), plant, opts, closed_loop=not isinstance(law, _core.ElevatorSchedule))


_default_command = command  # the parameter `command` of simulate_closed_loop shadows the function


def _judged(result, plant, opts, closed_loop, columns=None) -> Trajectory:
    """A Trajectory with the verdict of the default bounds (_core.VerdictBounds())."""
    from .metrics import verdict

    from .model import warn_if_out_of_range

    v = verdict(result, bounds=_core.VerdictBounds(), closed_loop=closed_loop, delta_max=plant.vehicle.delta_max,
                v_min=opts.v_min)
    trajectory = Trajectory(result, columns=columns, verdict=v)
    warn_if_out_of_range(result.metrics.to_dict()["max_alpha"], plant.options.hydrodynamics)
    return trajectory
