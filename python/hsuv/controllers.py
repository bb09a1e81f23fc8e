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

import copyreg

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

# The laws of the C++ registry, by kind: each one's settings class, law class and whether it
# inverts a nominal model. make() builds any of them from keywords named as its settings'
# fields; the functions below are the same with their keywords spelled out.
LAWS = {law["kind"]: law for law in _core.control_laws}

# The defaults of the keyword arguments below are those of the C++ structs (never restated here).
_SMC = _core.SlidingModeGains()
_FL = _core.FeedbackLinearizationGains()
_ADAPTIVE = _core.AdaptiveSettings()
_PID = _core.PidGains()
_MODEL = _core.ControllerConfig().model.name


def _is_struct(value) -> bool:
    return hasattr(type(value), "fields")


def _setting(name: str, value, default):
    """A keyword's value checked as the field's type (that of its C++ default)."""
    if isinstance(default, bool):
        return boolean(value, name)
    if hasattr(type(default), "__members__"):  # a choice: by its name
        return choice(value, dict(type(default).__members__), name)
    if isinstance(default, np.ndarray):
        return vector(value, name, len(default))
    return number(value, name)


def _fill(settings, given: dict, used: set):
    """Sets the fields of a settings struct (and of the structs nested in it) named in `given`."""
    for name, default, _, _ in type(settings).fields():
        if _is_struct(default):
            nested = getattr(settings, name)
            _fill(nested, given, used)
            setattr(settings, name, nested)
        elif name in given:
            setattr(settings, name, _setting(name, given[name], default))
            used.add(name)


def settings_of(kind: str, **given):
    """The settings struct of the law `kind`: the C++ defaults, then the given fields (nested
    structs, such as the adaptive law's SMC gains, take their fields by their own names)."""
    if not isinstance(kind, str) or kind not in LAWS:
        raise ValueError(f"controller.type must be one of {', '.join(map(repr, LAWS))}, got {kind!r}")
    settings = LAWS[kind]["settings_class"]()
    used: set = set()
    _fill(settings, given, used)
    unknown = [k for k in given if k not in used]
    if unknown:
        names = []
        _names(type(settings), names)
        raise InputTypeError(f"{kind} has no setting {unknown[0]!r}; its settings are {', '.join(names)}")
    settings.validate()
    return settings


def _names(cls, out: list):
    for name, default, _, _ in cls.fields():
        if _is_struct(default):
            _names(type(default), out)
        else:
            out.append(name)


def _require_model(model):
    if not isinstance(model, _core.Model):
        raise InputTypeError(f"model must be an hsuv.Model (the controller's nominal model), got {type(model).__name__}")
    return model


def make(kind: str, model: Model | None = None, controller_model: str | None = None, **settings) -> _core.Controller:
    """A controller by its kind (``LAWS``: "feedback_linearization", "smc", "adaptive_backstepping",
    "pid", "lqr"), its settings as keywords. A model-based law needs the nominal ``model`` and takes
    ``controller_model``; the others take neither."""
    s = settings_of(kind, **settings)
    law = LAWS[kind]
    if law["model_based"]:
        which = choice(_MODEL if controller_model is None else controller_model, CONTROLLER_MODELS, "controller_model")
        return law["law_class"](_require_model(model), s, which)
    if controller_model is not None:
        raise InputTypeError(f"{kind} inverts no model: controller_model does not apply")
    return law["law_class"](s)


def feedback_linearization(model: Model, kp: float = _FL.kp, kd: float = _FL.kd,
                           controller_model: str = _MODEL) -> _core.FeedbackLinearization:
    """Plain feedback linearisation (baseline). kp = c k, kd = c + k match the SMC's linear part."""
    return make("feedback_linearization", model, controller_model, kp=kp, kd=kd)


def sliding_mode(model: Model, c: float = _SMC.c, k: float = _SMC.k, q_s: float = _SMC.q_s, delta: float = _SMC.delta,
                 switching: str = _SMC.switching.name, controller_model: str = _MODEL) -> _core.SlidingModeController:
    """Model-following nonlinear SMC, eq. (9) corrected."""
    return make("smc", model, controller_model, c=c, k=k, q_s=q_s, delta=delta, switching=switching)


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
    given = dict(c=c, k=k, q_s=q_s, delta=delta, switching=switching, gamma=gamma, regressor=regressor, scale=scale,
                 weights=weights, phi_max=phi_max, backstep=backstep, density_scaled=density_scaled,
                 saturation_fade=saturation_fade)
    if phi_reference is not None:  # one entry per adapted parameter: 5 (vector) or 1 (scalar)
        n = 5 if choice(regressor, REGRESSORS, "regressor") == _core.AdaptiveRegressor.vector else 1
        ref = np.zeros(5)
        ref[:n] = vector(phi_reference, f"phi_reference (regressor {regressor!r})", n)
        given["phi_reference"] = ref
    return make("adaptive_backstepping", model, controller_model, **given)


def pid(kp: float = _PID.kp, ki: float = _PID.ki, kd: float = _PID.kd, k_aw: float = _PID.k_aw,
        delta_max: float = _PID.delta_max) -> _core.PidController:
    """PID on e1 = theta - z1r with back-calculation anti-windup (baseline). Gains in rad/rad."""
    return make("pid", kp=kp, ki=ki, kd=kd, k_aw=k_aw, delta_max=delta_max)


def as_controller(obj) -> _core.Controller:
    """A C++ controller as is, or a Python object with evaluate(inp, xc) wrapped for the C++ loop."""
    if isinstance(obj, _core.Controller):
        return obj
    if hasattr(obj, "evaluate"):
        return _core.PythonController(obj)
    raise InputTypeError(f"controller must be an hsuv controller or an object with evaluate(inp, xc), "
                    f"got {type(obj).__name__}")


# ------------------------------------------------------------------------------------------------
# The registry's laws pickle (to worker processes: hsuv.montecarlo(..., controller=law,
# num_workers=2)) as what builds them: kind, settings and, for a model-based law, its nominal
# model and the resolved controller model.
_KIND_OF_CLASS = {law["law_class"]: kind for kind, law in LAWS.items()}


def _rebuild_law(kind: str, settings, model=None, which=None):
    law = LAWS[kind]
    return law["law_class"](model, settings, which) if law["model_based"] else law["law_class"](settings)


def _reduce_law(law):
    kind = _KIND_OF_CLASS[type(law)]
    if LAWS[kind]["model_based"]:
        return _rebuild_law, (kind, law.settings, law.model, law.controller_model)
    return _rebuild_law, (kind, law.settings)


for _law_class in _KIND_OF_CLASS:
    copyreg.pickle(_law_class, _reduce_law)
