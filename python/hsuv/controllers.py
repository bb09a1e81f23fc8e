"""Control laws (the paper's sections 3-4, corrected: docs/controllers.md), C++ classes behind small factories.

Errors and sliding variable: e1 = theta - z1r, e2 = omega - z2r, s = c e1 + e2.

- ``feedback_linearization``: baseline, g3h u = z2r_dot - f3h - kd e2 - kp e1.
- ``sliding_mode`` (eq. 9, corrected): g3h u = z2r_dot - f3h - c e2 - k s - q_s l(s).
- ``adaptive_backstepping`` (eqs. 12-13, corrected): g3h u = z2r_dot - f3h - c e2 - e1
  - phihat . dbar(x) - k s - q_s l(s), phihat_dot = gamma dbar(x) s, with projection and the
  fade of adaptation under saturation; regressor "vector" (5 parameters) or "scalar" (the paper).
- ``pid``: baseline PID on e1 with back-calculation anti-windup.

``controller_model`` chooses the model the law inverts: "auto" (the default: the one that fits
the plant, "water" in paper density and "scheduled" in physical density), "water" (the paper
keeps the controller designed for the water), "scheduled" (the measured immersion), "air". ``switching``: "sign",
"boundary_layer" (eq. 16, l(s) = s/(|s| + delta)) or "saturation". Gains default to the paper's:
c 5, k 8, q_s 0.01 (the paper's "rho"), delta 0.05, gamma 20.

Your own controller in Python: any object with ``evaluate(inp, xc)`` returning ``delta_cmd``
[rad] or ``(delta_cmd, xc_dot)`` (inp is a ControlInput: t, x, theta_c, z1r, z2r, z2r_dot,
in_air), plus optional ``num_states``, ``state_names``, ``initial_states()``, ``name`` (default:
the class name). Returning ``ControlOutput(delta_cmd, s, lyapunov)`` logs the columns s and lyapunov (then they
must be finite); a float leaves them NaN, "not defined". It runs in
the C++ loop (the slow path: one Python call per evaluation). See docs/controllers.md.
"""
from __future__ import annotations

import numpy as np

from . import _core
from ._validate import InputTypeError, boolean, choice, number, vector
from .model import Model

CONTROLLER_MODELS = {"auto": _core.ControllerModel.auto, "water": _core.ControllerModel.water,
                     "scheduled": _core.ControllerModel.scheduled, "air": _core.ControllerModel.air}
SWITCHING = {"sign": _core.Switching.sign, "boundary_layer": _core.Switching.boundary_layer,
             "saturation": _core.Switching.saturation}
REGRESSORS = {"vector": _core.AdaptiveRegressor.vector, "scalar": _core.AdaptiveRegressor.scalar}

Controller = _core.Controller
ControlInput = _core.ControlInput
ControlOutput = _core.ControlOutput

# The defaults of the keyword arguments below are those of the C++ structs (never restated here).
_SMC = _core.SlidingModeGains()
_FL = _core.FeedbackLinearizationGains()
_ADAPTIVE = _core.AdaptiveSettings()
_PID = _core.PidGains()
_MODEL = _core.ControllerConfig().model.name


def _gains(c=_SMC.c, k=_SMC.k, q_s=_SMC.q_s, delta=_SMC.delta, switching=_SMC.switching.name) -> _core.SlidingModeGains:
    g = _core.SlidingModeGains()
    g.c, g.k, g.q_s, g.delta = number(c, "c"), number(k, "k"), number(q_s, "q_s"), number(delta, "delta")
    g.switching = choice(switching, SWITCHING, "switching")
    g.validate()
    return g


def _require_model(model):
    if not isinstance(model, _core.Model):
        raise InputTypeError(f"model must be an hsuv.Model (the controller's nominal model), got {type(model).__name__}")
    return model


def feedback_linearization(model: Model, kp: float = _FL.kp, kd: float = _FL.kd,
                           controller_model: str = _MODEL) -> _core.FeedbackLinearization:
    """Plain feedback linearisation (baseline). kp = c k, kd = c + k match the SMC's linear part."""
    g = _core.FeedbackLinearizationGains()
    g.kp, g.kd = number(kp, "kp"), number(kd, "kd")
    g.validate()
    return _core.FeedbackLinearization(_require_model(model), g, choice(controller_model, CONTROLLER_MODELS, "controller_model"))


def sliding_mode(model: Model, c: float = _SMC.c, k: float = _SMC.k, q_s: float = _SMC.q_s, delta: float = _SMC.delta,
                 switching: str = _SMC.switching.name, controller_model: str = _MODEL) -> _core.SlidingModeController:
    """Model-following nonlinear SMC, eq. (9) corrected."""
    return _core.SlidingModeController(_require_model(model), _gains(c, k, q_s, delta, switching),
                                       choice(controller_model, CONTROLLER_MODELS, "controller_model"))


def adaptive_backstepping(model: Model, c: float = _SMC.c, k: float = _SMC.k, q_s: float = _SMC.q_s,
                          delta: float = _SMC.delta, switching: str = _SMC.switching.name,
                          gamma: float = _ADAPTIVE.gamma, regressor: str = _ADAPTIVE.regressor.name,
                          scale=tuple(_ADAPTIVE.scale.tolist()), weights=tuple(_ADAPTIVE.weights.tolist()),
                          phi_max: float = _ADAPTIVE.phi_max, backstep: bool = _ADAPTIVE.backstep,
                          density_scaled: bool = _ADAPTIVE.density_scaled,
                          saturation_fade: bool = _ADAPTIVE.saturation_fade, phi_reference=None,
                          controller_model: str = _MODEL) -> _core.AdaptiveBacksteppingSMC:
    """Adaptive backstepping SMC, eqs. (12)-(13) corrected. phi_reference (the true parameter,
    if known: 5 entries for regressor "vector", 1 for "scalar") only enters the logged Lyapunov
    function V."""
    s = _core.AdaptiveSettings()
    s.gains = _gains(c, k, q_s, delta, switching)
    s.gamma = number(gamma, "gamma")
    s.regressor = choice(regressor, REGRESSORS, "regressor")
    s.scale = vector(scale, "scale", 5)
    s.weights = vector(weights, "weights", 5)
    s.phi_max = number(phi_max, "phi_max")
    s.backstep = boolean(backstep, "backstep")
    s.density_scaled = boolean(density_scaled, "density_scaled")
    s.saturation_fade = boolean(saturation_fade, "saturation_fade")
    if phi_reference is not None:  # one entry per adapted parameter: 5 (vector) or 1 (scalar)
        ref = np.zeros(5)
        n = 5 if s.regressor == _core.AdaptiveRegressor.vector else 1
        ref[:n] = vector(phi_reference, f"phi_reference (regressor {regressor!r})", n)
        s.phi_reference = ref
    s.validate()
    return _core.AdaptiveBacksteppingSMC(_require_model(model), s, choice(controller_model, CONTROLLER_MODELS, "controller_model"))


def pid(kp: float = _PID.kp, ki: float = _PID.ki, kd: float = _PID.kd, k_aw: float = _PID.k_aw,
        delta_max: float = _PID.delta_max) -> _core.PidController:
    """PID on e1 = theta - z1r with back-calculation anti-windup (baseline). Gains in rad/rad."""
    g = _core.PidGains()
    g.kp, g.ki, g.kd = number(kp, "kp"), number(ki, "ki"), number(kd, "kd")
    g.k_aw, g.delta_max = number(k_aw, "k_aw"), number(delta_max, "delta_max")
    g.validate()
    return _core.PidController(g)


KINDS = {
    "feedback_linearization": feedback_linearization,
    "smc": sliding_mode,
    "adaptive_backstepping": adaptive_backstepping,
    "pid": pid,
}


def make(kind: str, model: Model, **settings) -> _core.Controller:
    """A controller by name ("feedback_linearization", "smc", "adaptive_backstepping", "pid")."""
    if not isinstance(kind, str) or kind not in KINDS:
        raise ValueError(f"controller.type must be one of {', '.join(map(repr, KINDS))}, got {kind!r}")
    if kind == "pid":
        settings.pop("controller_model", None)
        return pid(**settings)
    return KINDS[kind](model, **settings)


def as_controller(obj) -> _core.Controller:
    """A C++ controller as is, or a Python object with evaluate(inp, xc) wrapped for the C++ loop."""
    if isinstance(obj, _core.Controller):
        return obj
    if hasattr(obj, "evaluate"):
        return _core.PythonController(obj)
    raise InputTypeError(f"controller must be an hsuv controller or an object with evaluate(inp, xc), "
                    f"got {type(obj).__name__}")
