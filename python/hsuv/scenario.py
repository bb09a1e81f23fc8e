"""Scenarios as data: TOML files -> a complete `_core.ScenarioConfig`.

A scenario file describes one run: vehicle, environment, model options, the plant-only errors,
controller, reference model, command, perturbation, initial state and simulation options, plus an
``[uncertainty]`` table kept verbatim for the Monte Carlo layer. The schema is in
docs/scenarios.md. Degrees appear only here, at the user-facing edge, and only in keys that say
so (``*_deg``, ``*_deg_s``); everything the C++ core sees is SI and radians.

    >>> import hsuv
    >>> scen = hsuv.load_scenario("paper-fig2", overrides=["controller.k=4"])
    >>> res = scen.run()                 # RK4, dt from the file
    >>> res.metrics["max_e1"]            # radians (res.metrics_deg() for printing)

One mechanism for single runs and batches: ``Scenario.config`` builds the ScenarioConfig the
C++ batch takes, and ``Scenario.run()`` runs that same config through ``_core.make_simulator``.
Defaults come from the C++ structs (``_core.ScenarioConfig()``, the presets), not from Python.
"""
from __future__ import annotations

import json
import math
import os
import re
import struct
from importlib import resources
from pathlib import Path

import numpy as np

from . import _core
from . import _validate
from . import presets as _presets
from .closed_loop import command as _command
from .controllers import CONTROLLER_MODELS, REGRESSORS, SWITCHING
from .model import DENSITY_MODES, EXIT_MODELS, HYDRODYNAMICS, choice, warn_if_out_of_range
from .params import ENVIRONMENT_FIELDS, VEHICLE_FIELDS, field_defaults, field_names, thrust_from_dict, thrust_to_dict
from .sea import SEA_KEYS, sea_from_dict, sea_to_dict
from .simulate import CONTROL_HOLDS, INTEGRATORS
from .trajectory import Trajectory

try:  # Python >= 3.11
    import tomllib as _toml
except ModuleNotFoundError:  # pragma: no cover - older Pythons
    try:
        import tomli as _toml
    except ModuleNotFoundError:
        _toml = None

__all__ = ["Scenario", "RunResult", "load_scenario", "list_scenarios", "scenario_path", "run_config",
           "compare_controllers", "config_to_dict", "dumps_toml", "parse_overrides", "SCHEMA"]

CONTROLLER_TYPES = dict(_core.ControllerKind.__members__)  # open_loop, then the laws of the registry
COMMAND_TYPES = ("sine", "step", "smooth_step", "table")

# Which controller keys each controller type reads. A key no law of the chosen type reads is
# refused (naming the types it applies to); an override that switches the type
# (controller.type=smc) drops the keys of the file's old type that the new type does not read,
# so one file can switch type with a single override. The same holds for [command].
# The keys of each law are the fields of its settings and of the structs nested in them (the
# C++ registry and field lists: _core.control_laws, _core.<Struct>.fields()), but not those set
# from other fields (key_fields()). A struct that several laws hold (the SMC gains: sliding_mode
# and adaptive.gains) is set in all of them, the law's own path first (the one its law reads).
def _law_settings() -> dict:
    """type -> ((paths, settings struct, keys), ...) of each law of the registry."""
    own: dict = {}
    for law in _core.control_laws:
        entries: list = []

        def walk(path, cls):
            keys = set(cls.key_fields())
            plain = []
            for name, default, _, _ in cls.fields():
                if hasattr(type(default), "fields"):  # a nested struct
                    walk(f"{path}.{name}", type(default))
                elif name in keys:
                    plain.append(name)
            entries.append((path, cls, tuple(plain)))

        walk(law["settings_member"], law["settings_class"])
        own[law["kind"]] = entries
    holders: dict = {}
    for entries in own.values():
        for path, cls, _ in entries:
            holders.setdefault(cls, []).append(path)
    return {kind: tuple(((path,) + tuple(p for p in holders[cls] if p != path), cls, keys)
                        for path, cls, keys in entries) for kind, entries in own.items()}


_CONTROLLER_SETTINGS = _law_settings()
_CHOICES = {_core.Switching: SWITCHING, _core.AdaptiveRegressor: REGRESSORS, _core.ExitModel: EXIT_MODELS,
            _core.DensityMode: DENSITY_MODES, _core.Hydrodynamics: HYDRODYNAMICS, _core.IntegratorKind: INTEGRATORS, _core.ControlHold: CONTROL_HOLDS}


def _field_value(section: str, key: str, value, default):
    """A scenario value for a C++ field, checked as the field's type (that of its default)."""
    if type(default) in _CHOICES:
        return _choice(section, key, value, _CHOICES[type(default)])
    if hasattr(type(default), "__members__"):  # a choice of a law's own: by its C++ names
        return _choice(section, key, value, dict(type(default).__members__))
    if isinstance(default, bool):
        return _bool(section, key, value)
    if isinstance(default, np.ndarray):
        return np.asarray(_vec(section, key, value, len(default)))
    if isinstance(default, int):
        return _int(section, key, value)
    return _num(section, key, value)


def _set_fields(obj, section: str, table: dict):
    """Sets the fields of a C++ struct from the keys of its scenario table."""
    defaults = field_defaults(type(obj))
    for key, value in table.items():
        setattr(obj, key, _field_value(section, key, value, defaults[key]))


def _plain(value):
    """A field's value as a scenario file writes it: a choice by name, a vector as a list."""
    if type(value) in _CHOICES:
        return value.name
    return value.tolist() if isinstance(value, np.ndarray) else value


def _controller_slots(kind: str) -> dict:
    """{key: (attribute paths in ControllerConfig, the C++ default)} of a controller type."""
    out = {}
    for paths, cls, keys in _CONTROLLER_SETTINGS.get(kind, ()):
        defaults = field_defaults(cls)
        for name in keys:
            out[name] = (tuple(f"{p}.{name}" for p in paths), defaults[name])
    return out


CONTROLLER_KEYS = {kind: tuple(_controller_slots(kind)) for kind in _CONTROLLER_SETTINGS}
CONTROLLER_KEYS["open_loop"] = ("elevator_deg",)
# The model-based laws also read [controller] model.
MODEL_BASED = tuple(law["kind"] for law in _core.control_laws if law["model_based"])
COMMAND_KEYS = {
    "sine": ("amplitude_deg", "frequency", "offset_deg"),
    "step": ("amplitude_deg", "t0", "offset_deg"),
    "smooth_step": ("amplitude_deg", "t0", "duration", "offset_deg"),
    "table": ("times", "values_deg", "offset_deg"),
}
PERTURBATION_FIELDS = field_names(_core.Perturbation)
# continuous_control = true is a shorthand for control_hold = "continuous" (false: "auto").
SIMULATION_FIELDS = ("t_end", "integrator", "dt", "rtol", "atol", "max_step", "control_period", "control_hold",
                     "continuous_control", "v_min", "omega_max", "max_steps", "max_log_rows", "event_tol")
_RESOLVED_SIMULATION = tuple(f for f in SIMULATION_FIELDS if f != "continuous_control")
# The [simulation] keys only some integrators read (RK4 has a fixed step, DOPRI5 and DOP853
# adapt it).
INTEGRATOR_KEYS = {"rk4": ("dt",), "dopri5": ("rtol", "atol", "max_step"), "dop853": ("rtol", "atol", "max_step")}
INITIAL_FIELDS = ("v", "alpha_deg", "omega_deg_s", "theta_deg", "x0", "y0")
# [verdict]: the bounds a run is judged by (_core.VerdictBounds); key -> (field, factor to SI).
VERDICT_FIELDS = {"settle_after": ("settle_after", 1.0), "max_e1_settled_deg": ("max_e1_settled", math.pi / 180),
                  "max_time_saturated": ("max_time_saturated", 1.0),
                  "max_theta_error_deg": ("max_theta_error", math.pi / 180), "max_omega": ("max_omega", 1.0)}

SCHEMA = {
    "vehicle": ("preset",) + VEHICLE_FIELDS + ("thrust", "delta_max_deg", "delta_rate_max_deg_s"),
    "environment": ("preset",) + ENVIRONMENT_FIELDS,
    "sea": SEA_KEYS,
    "model": field_names(_core.ModelOptions),
    "plant_errors": VEHICLE_FIELDS,
    "controller": ("type", "model") + tuple(dict.fromkeys(k for keys in CONTROLLER_KEYS.values() for k in keys)),
    "reference": ("k1", "k2", "wn", "zeta"),
    "command": ("type",) + tuple(dict.fromkeys(k for keys in COMMAND_KEYS.values() for k in keys)),
    "perturbation": PERTURBATION_FIELDS,
    "initial": INITIAL_FIELDS,
    "simulation": SIMULATION_FIELDS,
    "verdict": tuple(VERDICT_FIELDS),
    "uncertainty": None,  # free-form, kept verbatim
}
TOP_LEVEL = ("name", "description")
"""Keys allowed in each section (None: free-form). Top-level keys: name, description."""


# ------------------------------------------------------------------------------------------------
# TOML in and out
def _require_toml():
    if _toml is None:
        raise ImportError("reading TOML needs Python >= 3.11 (tomllib) or the 'tomli' package: pip install tomli")
    return _toml


_TOML_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _toml_string(text: str) -> str:
    """A TOML basic string: quote, backslash and every control character (U+0000..U+001F,
    U+007F) escaped; everything else as is (UTF-8)."""
    return '"' + "".join(_TOML_ESCAPES.get(c) or (f"\\u{ord(c):04X}" if ord(c) < 0x20 or ord(c) == 0x7F else c)
                         for c in text) + '"'


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_string(key)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(str(k))} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise ValueError(f"cannot write {value!r} ({type(value).__name__}) as TOML")


def _is_leaf(d: dict) -> bool:
    return not any(isinstance(v, dict) for v in d.values())


def dumps_toml(data: dict) -> str:
    """The TOML writer of scenario dicts: top-level dicts become [tables], deeper dicts of plain
    values inline tables (one line per uncertain parameter), deeper dicts of dicts [sub.tables].
    Floats are written with repr (the shortest text that reads back bit for bit), nan and
    +-inf as TOML's nan and +-inf. Kept in the package rather than taking tomli-w as a
    dependency: the input is this module's own dicts of numbers, strings, lists and tables, and
    tomli-w writes every nested table as a [section] (no inline tables). Tested against the
    reader (tomllib / tomli) on random documents."""
    lines = []
    for key, value in data.items():
        if not isinstance(value, dict):
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")

    def table(path, d):
        lines.append("")
        lines.append("[" + ".".join(_toml_key(p) for p in path) + "]")
        subtables = []
        for k, v in d.items():
            if isinstance(v, dict) and not _is_leaf(v):
                subtables.append((k, v))
            else:
                lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
        for k, v in subtables:
            table(path + [k], v)

    for key, value in data.items():
        if isinstance(value, dict):
            table([key], value)
    return "\n".join(lines).lstrip("\n") + "\n"


def _parse_value(text: str):
    """A TOML value ("4", "[1, 2]", '"physical"', "true"); anything else is a bare string."""
    toml = _require_toml()
    try:
        return toml.loads("v = " + text)["v"]
    except toml.TOMLDecodeError:
        return text.strip()


def _split_key(path: str) -> list:
    parts = re.findall(r'"((?:[^"\\]|\\.)*)"|([^.]+)', path.strip())
    keys = [q if q else b.strip() for q, b in parts]
    if not keys or any(k == "" for k in keys):
        raise ValueError(f"override key {path!r} is not of the form section.key")
    return keys


def parse_overrides(overrides) -> dict:
    """Overrides as a nested dict. Accepts None, a dict (nested {"controller": {"k": 4}} or flat
    {"controller.k": 4}) or a list of "section.key=value" strings, value parsed as a TOML value
    (bare words are strings: model.density=physical)."""
    out: dict = {}
    if overrides is None:
        return out
    if isinstance(overrides, str):
        overrides = [overrides]
    if isinstance(overrides, dict):
        items = list(overrides.items())
    else:
        items = []
        for item in overrides:
            if not isinstance(item, str) or "=" not in item:
                raise ValueError(f"override {item!r} must look like section.key=value")
            key, _, text = item.partition("=")
            items.append((key.strip(), _parse_value(text)))
    for key, value in items:
        keys = _split_key(key) if isinstance(key, str) else [key]
        if isinstance(value, dict) and len(keys) == 1:
            _merge(out.setdefault(keys[0], {}), value)
            continue
        node = out
        for k in keys[:-1]:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                raise ValueError(f"override {key!r}: {k!r} is not a table")
        node[keys[-1]] = value
    return out


def _merge(base: dict, extra: dict) -> dict:
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _merge(base[k], v)
        else:
            base[k] = _deepcopy(v)
    return base


def _deepcopy(v):
    if isinstance(v, dict):
        return {k: _deepcopy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_deepcopy(x) for x in v]
    return v


# ------------------------------------------------------------------------------------------------
# shipped scenarios
def _scenario_dir():
    return resources.files("hsuv") / "scenarios"


def list_scenarios() -> list:
    """Names of the scenarios shipped with hsuv (the paper's first)."""
    names = sorted(p.name[:-5] for p in _scenario_dir().iterdir() if p.name.endswith(".toml"))
    order = ["paper-fig2", "paper-fig3", "paper-phi2", "paper-fig2-physical", "paper-fig3-physical", "exit-water-model"]
    return [n for n in order if n in names] + [n for n in names if n not in order]


def scenario_path(name: str):
    """The packaged file of a shipped scenario (an importlib.resources Traversable)."""
    p = _scenario_dir() / f"{name}.toml"
    if not p.is_file():
        raise ValueError(f"unknown scenario {name!r}; shipped scenarios are {', '.join(list_scenarios())} "
                         "(or give the path of a .toml file)")
    return p


def load_scenario(name_or_path, overrides=None) -> "Scenario":
    """A Scenario by shipped name (``hsuv.list_scenarios()``) or from a TOML file path, with
    overrides (a dict, or "section.key=value" strings). ValueError for unknown keys/values."""
    toml = _require_toml()
    text = str(name_or_path)
    path = Path(os.path.expanduser(text))
    if isinstance(name_or_path, os.PathLike) or text.endswith(".toml") or os.sep in text:
        if not path.is_file():
            raise ValueError(f"scenario file {text!r} does not exist")
        source, raw = str(path), path.read_text(encoding="utf-8")
    else:
        res = scenario_path(text)
        source, raw = f"hsuv:scenarios/{text}.toml", res.read_text(encoding="utf-8")
    try:
        data = toml.loads(raw)
    except toml.TOMLDecodeError as exc:
        raise ValueError(f"{source}: invalid TOML: {exc}") from None
    return Scenario(data, overrides=overrides, source=source)


# ------------------------------------------------------------------------------------------------
def _num(section, key, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"[{section}] {key} must be a number, got {value!r}")
    return float(value)


def _int(section, key, value) -> int:
    """A count (max_steps ...): a whole number in [1, 2**63 - 1] (what the C++ long holds)."""
    return _validate.integer(_num(section, key, value), f"[{section}] {key}", lo=1, hi=2**63 - 1)


def _bool(section, key, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"[{section}] {key} must be true or false, got {value!r}")
    return bool(value)


def _vec(section, key, value, n=None) -> list:
    if not isinstance(value, (list, tuple, np.ndarray)):
        raise ValueError(f"[{section}] {key} must be an array of numbers, got {value!r}")
    out = [_num(section, key, v) for v in value]
    if n is not None and len(out) != n:
        raise ValueError(f"[{section}] {key} must have {n} entries, got {len(out)}")
    return out


def _choice(section, key, value, options):
    try:
        return choice(value, options, f"[{section}] {key}")
    except ValueError:
        raise ValueError(f"[{section}] {key} must be one of {', '.join(map(repr, options))}, got {value!r}") from None


def _check_keys(data: dict):
    for key, value in data.items():
        if key in TOP_LEVEL:
            if not isinstance(value, str):
                raise ValueError(f"top-level key {key!r} must be a string")
            continue
        if key not in SCHEMA:
            raise ValueError(f"unknown section [{key}] (top level); sections are {', '.join(SCHEMA)} "
                             f"and keys {', '.join(TOP_LEVEL)}")
        if not isinstance(value, dict):
            raise ValueError(f"[{key}] must be a table")
        allowed = SCHEMA[key]
        if allowed is None:
            continue
        for k in value:
            if k not in allowed:
                raise ValueError(f"unknown key {k!r} in section [{key}]; keys are {', '.join(allowed)}")


def _copy_vehicle(v):
    # Field by field: params.VehicleParams.copy recurses without end (reported; see docs).
    out = _core.VehicleParams()
    for f in VEHICLE_FIELDS:
        setattr(out, f, getattr(v, f))
    out.thrust = thrust_from_dict(thrust_to_dict(v.thrust))
    return out


def _vehicle_fields(v) -> dict:
    return {f: getattr(v, f) for f in VEHICLE_FIELDS}


def _set_geometry(vehicle, section, sec, value_of):
    """L and d first: S and V follow them (VehicleParams.set_length / set_diameter) unless the
    table gives S or V too, which are set after and win."""
    for key, setter in (("L", vehicle.set_length), ("d", vehicle.set_diameter)):
        if key in sec:
            value = value_of(key, sec[key])
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"[{section}] {key} must be a finite number > 0, got {value!r}")
            setter(value)


def build_config(data: dict) -> _core.ScenarioConfig:
    """The complete ScenarioConfig a scenario dict describes (validated)."""
    _check_keys(data)
    cfg = _core.ScenarioConfig()  # the C++ defaults

    # vehicle: preset + SI field overrides (+ delta_max_deg)
    sec = data.get("vehicle", {})
    preset = sec.get("preset", "torpedo_533")
    if not isinstance(preset, str) or preset not in _presets.NAMES:
        raise ValueError(f"[vehicle] preset must be one of {', '.join(map(repr, _presets.NAMES))}, got {preset!r}")
    vehicle = _presets.vehicle(preset)
    _set_geometry(vehicle, "vehicle", sec, lambda key, value: _num("vehicle", key, value))
    for key, value in sec.items():
        if key in ("preset", "L", "d"):
            continue
        if key == "thrust":
            try:
                vehicle.thrust = thrust_from_dict(value)
            except (ValueError, KeyError, TypeError) as exc:
                raise ValueError(f"[vehicle] thrust: {exc}") from None
        elif key == "delta_max_deg":
            if "delta_max" in sec:
                raise ValueError("[vehicle] give delta_max or delta_max_deg, not both")
            vehicle.delta_max = math.radians(_num("vehicle", key, value))
        elif key == "delta_rate_max_deg_s":
            if "delta_rate_max" in sec:
                raise ValueError("[vehicle] give delta_rate_max or delta_rate_max_deg_s, not both")
            vehicle.delta_rate_max = math.radians(_num("vehicle", key, value))
        else:
            setattr(vehicle, key, _num("vehicle", key, value))

    # plant: nominal with the relative errors (the controller keeps the nominal model)
    plant = _copy_vehicle(vehicle)
    errors = data.get("plant_errors", {})
    _set_geometry(plant, "plant_errors", errors, lambda key, value: getattr(vehicle, key) * (1.0 + _num("plant_errors", key, value)))
    for key, value in errors.items():
        if key not in ("L", "d"):
            setattr(plant, key, getattr(vehicle, key) * (1.0 + _num("plant_errors", key, value)))
    given_in_degrees = {si: key for key, si in (("delta_max_deg", "delta_max"),
                                                 ("delta_rate_max_deg_s", "delta_rate_max")) if key in sec}
    for which, v in (("vehicle", vehicle), ("plant (vehicle with plant_errors)", plant)):
        try:
            v.validate()
        except ValueError as exc:
            note = "".join(f" (from [vehicle] {key} = {sec[key]!r})" for si, key in given_in_degrees.items()
                           if f"VehicleParams.{si} " in str(exc))
            raise ValueError(f"{which}: {exc}{note}") from None
    cfg.vehicle, cfg.plant_vehicle = vehicle, plant

    # environment
    sec = data.get("environment", {})
    env_preset = sec.get("preset", preset)
    if not isinstance(env_preset, str) or env_preset not in _presets.NAMES:
        raise ValueError(f"[environment] preset must be one of {', '.join(map(repr, _presets.NAMES))}, got {env_preset!r}")
    env = _presets.environment(env_preset)
    for key, value in sec.items():
        if key != "preset":
            setattr(env, key, _num("environment", key, value))
    if "sea" in data:
        env.sea = sea_from_dict(data["sea"])
    cfg.environment = env

    # model options
    _set_fields(cfg.model, "model", data.get("model", {}))

    _build_controller(cfg, data.get("controller", {}))

    # reference model
    sec = data.get("reference", {})
    if ("wn" in sec or "zeta" in sec) and ("k1" in sec or "k2" in sec):
        raise ValueError("[reference] give k1, k2 or wn, zeta, not both")
    if "wn" in sec or "zeta" in sec:
        if not ("wn" in sec and "zeta" in sec):
            raise ValueError("[reference] give both wn and zeta")
        cfg.reference = _core.ReferenceModel.from_wn_zeta(_num("reference", "wn", sec["wn"]),
                                                          _num("reference", "zeta", sec["zeta"]))
    else:
        ref = cfg.reference
        ref.k1 = _num("reference", "k1", sec.get("k1", ref.k1))
        ref.k2 = _num("reference", "k2", sec.get("k2", ref.k2))

    cfg.command = _build_command(data.get("command", {}))

    # perturbation
    _set_fields(cfg.perturbation, "perturbation", data.get("perturbation", {}))

    # initial state (degrees at this edge)
    sec = data.get("initial", {})
    x0 = np.array(cfg.x0, dtype=float)
    conv = {"v": (0, 1.0), "alpha_deg": (1, math.pi / 180), "omega_deg_s": (2, math.pi / 180),
            "theta_deg": (3, math.pi / 180), "x0": (4, 1.0), "y0": (5, 1.0)}
    for key, value in sec.items():
        i, f = conv[key]
        x0[i] = _validate.number(_num("initial", key, value), f"[initial] {key}") * f
    cfg.x0 = x0

    # simulation options
    sec = data.get("simulation", {})
    o = cfg.options
    integrator = sec.get("integrator", o.integrator.name)
    _refuse_other_integrator_keys(integrator, sec, "[simulation]")
    if "continuous_control" in sec:
        flag = _bool("simulation", "continuous_control", sec["continuous_control"])
        if "control_hold" in sec:
            raise ValueError("[simulation] give control_hold or continuous_control, not both")
        o.control_hold = CONTROL_HOLDS["continuous" if flag else "auto"]
    _set_fields(o, "simulation", {k: v for k, v in sec.items() if k != "continuous_control"})

    # verdict bounds (degrees at this edge)
    vb = cfg.verdict
    for key, value in data.get("verdict", {}).items():
        field, factor = VERDICT_FIELDS[key]
        setattr(vb, field, _num("verdict", key, value) * factor)
    try:
        vb.validate()
    except ValueError as exc:
        raise ValueError(f"[verdict] {exc}") from None

    try:
        cfg.validate()
    except ValueError as exc:
        raise ValueError(f"invalid scenario: {exc}") from None
    return cfg


def _refuse_other_integrator_keys(integrator, keys, where: str):
    if not isinstance(integrator, str) or integrator not in INTEGRATOR_KEYS:
        return  # an unknown integrator is refused with the list of integrators
    for key in keys:
        owners = [other for other, own in INTEGRATOR_KEYS.items() if key in own]
        if owners and integrator not in owners:
            raise ValueError(f"{where} {key} does nothing for integrator {integrator!r}: it applies to "
                             f"{' and '.join(map(repr, owners))}; remove it or change the integrator")


def _build_controller(cfg, sec: dict):
    k = cfg.controller
    kind = sec.get("type", k.kind.name)
    k.kind = _choice("controller", "type", kind, CONTROLLER_TYPES)
    kind = k.kind.name
    used = CONTROLLER_KEYS[kind] + (("model",) if kind in MODEL_BASED else ())
    for key in sec:
        if key != "type" and key not in used:
            readers = [t for t, keys in CONTROLLER_KEYS.items() if key in keys]
            if key == "model":
                readers = list(MODEL_BASED)
            raise ValueError(f"[controller] {key} does nothing for type {kind!r}: it applies to "
                             f"{', '.join(map(repr, readers))}; remove it or change the type")
    if "model" in sec:
        k.model = _choice("controller", "model", sec["model"], CONTROLLER_MODELS)
    slots = _controller_slots(kind)
    for key in used:
        if key not in sec or key == "model":
            continue
        value = sec[key]
        if key == "elevator_deg":
            k.open_loop_elevator = math.radians(_num("controller", key, value))
            continue
        paths, default = slots[key]
        value = _field_value("controller", key, value, default)
        for path in paths:
            _set_path(k, path, value)
    # The PID's anti-windup assumes the plant's actuator limit.
    k.pid.delta_max = cfg.plant_vehicle.delta_max
    for part in (k.sliding_mode, k.adaptive, k.feedback_linearization, k.pid):
        try:
            part.validate()
        except ValueError as exc:
            raise ValueError(f"[controller] {exc}") from None


def _get_path(obj, path: str):
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def _set_path(obj, path: str, value):
    head, _, last = path.rpartition(".")
    setattr(_get_path(obj, head) if head else obj, last, value)


def _build_command(sec: dict):
    kind = sec.get("type", "sine")
    if kind not in COMMAND_TYPES:
        raise ValueError(f"[command] type must be one of {', '.join(map(repr, COMMAND_TYPES))}, got {kind!r}")
    for key in sec:
        if key != "type" and key not in COMMAND_KEYS[kind]:
            readers = [t for t, keys in COMMAND_KEYS.items() if key in keys]
            raise ValueError(f"[command] {key} does nothing for type {kind!r}: it applies to "
                             f"{', '.join(map(repr, readers))}; remove it or change the type")
    kw = {}
    for key in COMMAND_KEYS[kind]:
        if key in sec:
            kw[key] = _vec("command", key, sec[key]) if key in ("times", "values_deg") else _num("command", key, sec[key])
    try:
        return _command(kind, **kw)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"[command] {exc}") from None


# ------------------------------------------------------------------------------------------------
def config_to_dict(cfg: _core.ScenarioConfig) -> dict:
    """Every field of a ScenarioConfig as plain Python values (SI, enums by name): for
    comparing configs and for debugging a batch."""
    def fields(obj, names):
        out = {}
        for n in names:
            v = getattr(obj, n)
            if hasattr(v, "name") and hasattr(v, "value") and not isinstance(v, (int, float)):
                v = v.name
            elif isinstance(v, np.ndarray):
                v = v.tolist()
            out[n] = v
        return out

    k = cfg.controller
    sm = field_names(_core.SlidingModeGains)
    return {
        "vehicle": {**_vehicle_fields(cfg.vehicle), "thrust": thrust_to_dict(cfg.vehicle.thrust)},
        "plant_vehicle": {**_vehicle_fields(cfg.plant_vehicle), "thrust": thrust_to_dict(cfg.plant_vehicle.thrust)},
        "environment": fields(cfg.environment, ENVIRONMENT_FIELDS),
        "sea": sea_to_dict(cfg.environment.sea),
        "model": fields(cfg.model, field_names(_core.ModelOptions)),
        "controller": {
            "kind": k.kind.name, "model": k.model.name, "open_loop_elevator": k.open_loop_elevator,
            "feedback_linearization": fields(k.feedback_linearization, field_names(_core.FeedbackLinearizationGains)),
            "sliding_mode": fields(k.sliding_mode, sm),
            "adaptive": {**fields(k.adaptive, tuple(f for f in field_names(_core.AdaptiveSettings) if f != "gains")),
                         "gains": fields(k.adaptive.gains, sm)},
            "pid": fields(k.pid, field_names(_core.PidGains)),
            "lqr": fields(k.lqr, field_names(_core.LqrSettings)),
        },
        "reference": fields(cfg.reference, field_names(_core.ReferenceModel)),
        "command": fields(cfg.command, field_names(_core.Command)),
        "perturbation": fields(cfg.perturbation, PERTURBATION_FIELDS),
        "options": fields(cfg.options, SIMULATION_FIELDS + ("t_eval",)),
        "x0": np.asarray(cfg.x0).tolist(),
        "verdict": fields(cfg.verdict, field_names(_core.VerdictBounds)),
    }


def _deg(x: float) -> float:
    """Radians to degrees for dumps: the shortest degree value that reads back to exactly x
    (30.0, not 29.999999999999996, yet 0.1234567890123456 stays all its digits)."""
    x = float(x)
    d = math.degrees(x)
    if not math.isfinite(d):
        return d
    candidates = [float(f"{d:.{n}g}") for n in (12, 15, 16, 17)]
    up = down = d
    for _ in range(8):  # radians() is monotone: a preimage, if any, is a few ulps away
        up, down = math.nextafter(up, math.inf), math.nextafter(down, -math.inf)
        candidates += [up, down]
    for c in candidates:
        if math.radians(c) == x:
            return c
    return d  # no degree value reads back to x: to_toml() refuses, naming the field


def _resolved(data: dict, cfg) -> dict:
    """The scenario with every setting explicit (read back from the built config)."""
    vehicle = data.get("vehicle", {})
    out = {"name": data.get("name", ""), "description": data.get("description", "")}
    v = cfg.vehicle
    vd = {"preset": vehicle.get("preset", "torpedo_533")}
    # L and d are applied first when read back (S and V follow them), then S and V as written.
    for f in VEHICLE_FIELDS:
        if f == "delta_max":
            vd["delta_max_deg"] = _deg(v.delta_max)
        elif f == "delta_rate_max":
            vd["delta_rate_max_deg_s"] = _deg(v.delta_rate_max)
        else:
            vd[f] = getattr(v, f)
    vd["thrust"] = thrust_to_dict(v.thrust)
    out["vehicle"] = vd
    out["environment"] = {"preset": data.get("environment", {}).get("preset", vd["preset"]),
                          **{f: getattr(cfg.environment, f) for f in ENVIRONMENT_FIELDS}}
    if "sea" in data or cfg.environment.sea.active():
        out["sea"] = sea_to_dict(cfg.environment.sea)
    mo = cfg.model
    out["model"] = {f: _plain(getattr(mo, f)) for f in field_names(_core.ModelOptions)}
    out["plant_errors"] = {k: float(x) for k, x in data.get("plant_errors", {}).items()}
    k = cfg.controller
    kind = k.kind.name
    cd = {"type": kind}
    if kind in MODEL_BASED:
        cd["model"] = k.model.name  # "auto" stays "auto": it tracks a density changed later
    slots = _controller_slots(kind)
    for key in CONTROLLER_KEYS[kind]:
        if key == "elevator_deg":
            cd[key] = _deg(k.open_loop_elevator)
            continue
        paths, _ = slots[key]
        value = _get_path(k, paths[0])
        cd[key] = _plain(value)
    out["controller"] = cd
    out["reference"] = {"k1": cfg.reference.k1, "k2": cfg.reference.k2}
    c = cfg.command
    ckind = c.kind.name
    if ckind == "table":  # the file's values (the C++ table holds them with the offset added)
        given = data.get("command", {})
        out["command"] = {"type": "table", "times": list(given["times"]), "values_deg": list(given["values_deg"]),
                          "offset_deg": given.get("offset_deg", 0.0)}
    elif ckind not in COMMAND_KEYS:
        raise ValueError(f"a {ckind} command cannot be written to TOML (types are {', '.join(COMMAND_TYPES)})")
    else:
        fields = {"amplitude_deg": _deg(c.amplitude), "frequency": c.frequency, "t0": c.t0,
                  "duration": c.duration, "offset_deg": _deg(c.offset)}
        out["command"] = {"type": ckind, **{key: fields[key] for key in COMMAND_KEYS[ckind]}}
    p = cfg.perturbation
    out["perturbation"] = {f: _plain(getattr(p, f)) for f in PERTURBATION_FIELDS}
    x0 = np.asarray(cfg.x0)
    out["initial"] = {"v": float(x0[0]), "alpha_deg": _deg(x0[1]), "omega_deg_s": _deg(x0[2]),
                      "theta_deg": _deg(x0[3]), "x0": float(x0[4]), "y0": float(x0[5])}
    o = cfg.options
    other = {k for keys in INTEGRATOR_KEYS.values() for k in keys} - set(INTEGRATOR_KEYS[o.integrator.name])
    out["simulation"] = {f: (getattr(o, f).name if f in ("integrator", "control_hold") else getattr(o, f))
                         for f in _RESOLVED_SIMULATION if f not in other}
    vb = cfg.verdict
    out["verdict"] = {key: (_deg(getattr(vb, field)) if factor != 1.0 else getattr(vb, field))
                      for key, (field, factor) in VERDICT_FIELDS.items()}
    if "uncertainty" in data:
        out["uncertainty"] = _deepcopy(data["uncertainty"])
    return out


# ------------------------------------------------------------------------------------------------
class Scenario:
    """One run description loaded from TOML (see docs/scenarios.md for the schema).

    Attributes: ``name``, ``description``, ``source`` (file it came from), ``data`` (the
    scenario dict, overrides merged in), ``uncertainty`` (the [uncertainty] table, verbatim).
    ``config`` is the live, complete ``_core.ScenarioConfig``: what ``run()`` simulates and
    ``to_dict()`` / ``to_toml()`` dump (every setting explicit, floats exact), so an edit
    (``scen.config.options.t_end = 3``) acts on both. ``with_overrides()`` starts from the
    file's settings and refuses a scenario whose config was edited in place."""

    data: dict
    source: str | None
    name: str
    description: str
    uncertainty: dict

    def __init__(self, data: dict, overrides=None, source: str | None = None):
        if not isinstance(data, dict):
            raise ValueError("a scenario is a table (dict)")
        base, extra = _deepcopy(data), parse_overrides(overrides)
        _drop_keys_of_old_type(base, extra)
        # The reference model is given as (k1, k2) or (wn, zeta): an override of one pair
        # replaces the other pair of the file.
        ref_new, ref_old = extra.get("reference", {}), base.get("reference")
        if isinstance(ref_new, dict) and isinstance(ref_old, dict):
            for given, other in ((("wn", "zeta"), ("k1", "k2")), (("k1", "k2"), ("wn", "zeta"))):
                if any(k in ref_new for k in given):
                    for k in other:
                        ref_old.pop(k, None)
        self.data = _merge(base, extra)
        self.source = source
        self._config = build_config(self.data)  # validates everything once, at load
        self.name = self.data.get("name", Path(source).stem if source else "scenario")
        self.description = self.data.get("description", "")
        self.uncertainty = _deepcopy(self.data.get("uncertainty", {}))

    @classmethod
    def from_dict(cls, data: dict, overrides=None) -> "Scenario":
        return cls(data, overrides=overrides)

    @classmethod
    def from_toml(cls, text: str, overrides=None) -> "Scenario":
        toml = _require_toml()
        try:
            return cls(toml.loads(text), overrides=overrides)
        except toml.TOMLDecodeError as exc:
            raise ValueError(f"invalid TOML: {exc}") from None

    def with_overrides(self, overrides) -> "Scenario":
        """A new Scenario: this one's file settings with more overrides. Refused when this
        scenario's config was edited in place (the edit is not in its settings: give it as an
        override instead, or dump the edited scenario with to_toml() and load that)."""
        edited = self._edits()
        if edited:
            raise ValueError(f"this scenario's config was edited in place ({', '.join(edited[:3])}); "
                             "with_overrides starts from its settings: give the edit as an override "
                             "or load Scenario.from_toml(scen.to_toml())")
        return Scenario(self.data, overrides=overrides, source=self.source)

    def _edits(self) -> list:
        """Fields of the live config that its settings (data) no longer build."""
        return _differences(config_to_dict(build_config(self.data)), config_to_dict(self._config))

    def settings(self) -> dict:
        """A scenario dict that builds the live config exactly: the file's settings, or after an
        in-place edit of ``config`` its exact resolved dump (what a Dask worker rebuilds)."""
        if not self._edits():
            return _deepcopy(self.data)
        return _require_toml().loads(self.to_toml())

    @property
    def config(self) -> _core.ScenarioConfig:
        """The live complete ScenarioConfig: run(), to_toml() and the Monte Carlo layer use it,
        so editing it in place acts (``scen.config.options.t_end = 3``)."""
        return self._config

    @config.setter
    def config(self, cfg: _core.ScenarioConfig):
        if not isinstance(cfg, _core.ScenarioConfig):
            raise ValueError(f"Scenario.config must be an hsuv ScenarioConfig, got {type(cfg).__name__}")
        cfg.validate()
        self._config = _core.copy_config(cfg)

    @property
    def delta_max(self) -> float:
        """The plant's elevator limit [rad] (the one the actuator saturates at)."""
        return self._config.plant_vehicle.delta_max

    def to_dict(self, resolved: bool = True) -> dict:
        """The scenario as a dict: every setting explicit (resolved=True, what dump-config
        prints) or only what the file and the overrides say (resolved=False). Both load back
        to the same config."""
        return _resolved(self.data, self._config) if resolved else _deepcopy(self.data)

    def to_toml(self, resolved: bool = True) -> str:
        """The scenario as TOML. Resolved dumps load back to the same config bit for bit; a
        config edited in place so that no file can say it (a plant not equal to vehicle x (1 +
        plant_errors), an angle no degree value reads back to) is refused, naming the field."""
        text = dumps_toml(self.to_dict(resolved))
        if resolved:
            back = config_to_dict(build_config(_require_toml().loads(text)))
            lost = _differences(config_to_dict(self._config), back)
            if lost:
                raise ValueError(f"this scenario's config cannot be written exactly as TOML: {', '.join(lost[:5])} "
                                 "would read back differently (edit the settings, not the config, for these)")
        return text

    def nominal_model(self):
        """The controller's nominal model (vehicle without plant_errors) as an hsuv.Model."""
        from .model import nominal_model

        return nominal_model(self._config)

    def run(self, integrator=None, dt=None, rtol=None, atol=None, t_eval=None, controller=None,
            **sim_overrides) -> "RunResult":
        """Simulate this scenario's config. Keyword arguments override [simulation] for this
        run only (t_end, max_step, control_period, control_hold, v_min, omega_max, ...).
        ``controller``: replace the [controller] law by your own (an hsuv controller or a Python
        object with evaluate(inp, xc), see hsuv.controllers); plant, reference, command,
        perturbation, options and initial state stay the scenario's."""
        cfg = _core.copy_config(self._config)  # the keyword overrides are for this run only
        o = cfg.options
        if integrator is not None:
            o.integrator = _choice("simulation", "integrator", integrator, INTEGRATORS)
        given = [k for k, v in (("dt", dt), ("rtol", rtol), ("atol", atol)) if v is not None]
        _refuse_other_integrator_keys(o.integrator.name, given + [k for k in sim_overrides if k == "max_step"],
                                      "run():")
        for key, value in (("dt", dt), ("rtol", rtol), ("atol", atol)):
            if value is not None:
                setattr(o, key, _validate.number(value, key, lo=0.0, lo_open=True))
        if t_eval is not None:
            o.t_eval = _validate.vector(np.ravel(t_eval) if isinstance(t_eval, np.ndarray) else t_eval,
                                        "t_eval").tolist()
        if sim_overrides:
            unknown = [k for k in sim_overrides if k not in SIMULATION_FIELDS or k == "integrator"]
            if unknown:
                raise ValueError(f"unknown simulation option {unknown[0]!r}; options are {', '.join(SIMULATION_FIELDS)}")
            # the same parsing as the [simulation] table
            build_sim = build_config({"simulation": dict(sim_overrides)}).options
            for key in sim_overrides:
                if key == "continuous_control":
                    o.control_hold = build_sim.control_hold
                else:
                    setattr(o, key, getattr(build_sim, key))
        o.validate()
        if controller is not None:
            from .controllers import as_controller

            plant = _core.Model(cfg.plant_vehicle, cfg.environment, cfg.model)
            law = as_controller(controller)
            sim = _core.Simulator(plant, law, cfg.reference, cfg.command, cfg.perturbation, o)
            return RunResult(sim.run(cfg.x0), cfg, scenario=self, label=law.name, controller_name=law.name,
                             closed_loop=not isinstance(law, _core.ElevatorSchedule))
        return run_config(cfg, scenario=self)

    def __repr__(self):
        k = self._config.controller
        return (f"Scenario({self.name!r}, controller={k.kind.name!r}/{controller_model_name(self._config)!r}, "
                f"density={self._config.model.density.name!r}, t_end={self._config.options.t_end:g})")

    def __reduce__(self):  # rebuilt (and validated) from its data, then its live config (an in-place edit kept)
        return _rebuild_scenario, (self.data, self.source, self._config)

    def _repr_markdown_(self) -> str:
        head = f"**Scenario `{self.name}`**" + (f": {self.description}" if self.description else "")
        src = f"\n\nsource: `{self.source}`" if self.source else ""
        return f"{head}{src}\n\n```toml\n{self.to_toml(resolved=False)}```\n"


def _rebuild_scenario(data, source, config=None):
    scen = Scenario(data, source=source)
    if config is not None:
        scen.config = config  # validated and copied
    return scen


def controller_model_name(cfg: _core.ScenarioConfig) -> str:
    """The model the configured law inverts, "auto" resolved ("water" in paper density,
    "scheduled" in physical density); "none" for laws without a model (pid, open_loop)."""
    if cfg.controller.kind.name not in MODEL_BASED:
        return "none"
    return _core.make_controller(cfg).controller_model.name


def _drop_keys_of_old_type(base: dict, extra: dict):
    """An override that switches [controller] or [command] type drops the file's keys that the
    new type does not read (they described the old one); keys given with the override are kept,
    so a key that does not apply to the new type is still refused."""
    for section, readers in (("controller", CONTROLLER_KEYS), ("command", COMMAND_KEYS)):
        new, old = extra.get(section), base.get(section)
        if not (isinstance(new, dict) and isinstance(old, dict) and isinstance(new.get("type"), str)):
            continue  # (a type that is not a string is refused when the config is built)
        old_type = old.get("type", "adaptive_backstepping" if section == "controller" else "sine")
        if new["type"] == old_type or new["type"] not in readers:
            continue
        keep = set(readers[new["type"]]) | {"type"}
        if section == "controller" and new["type"] in MODEL_BASED:
            keep.add("model")
        for key in list(old):
            if key not in keep:
                del old[key]
    new, old = extra.get("simulation"), base.get("simulation")
    if isinstance(new, dict) and isinstance(old, dict) and isinstance(new.get("integrator"), str) and \
            new["integrator"] in INTEGRATOR_KEYS:
        own = INTEGRATOR_KEYS[new["integrator"]]
        for keys in INTEGRATOR_KEYS.values():
            for k in keys:
                if k not in own:
                    old.pop(k, None)


def _bits(v):
    if isinstance(v, float):
        return struct.pack("<d", v)
    return v


def _differences(a, b, path="") -> list:
    """Dotted paths where two config_to_dict trees differ (floats compared bit for bit)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in dict.fromkeys(list(a) + list(b)):
            out += _differences(a.get(k), b.get(k), f"{path}.{k}" if path else str(k))
        return out
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [path]
        return [p for i, (x, y) in enumerate(zip(a, b)) for p in _differences(x, y, f"{path}[{i}]")][:1]
    return [] if type(a) is type(b) and _bits(a) == _bits(b) else [path]


def run_config(cfg: _core.ScenarioConfig, scenario: Scenario | None = None, label: str | None = None) -> "RunResult":
    """Run one ScenarioConfig (the same path a Scenario and the Monte Carlo layer use)."""
    cfg.validate()
    sim = _core.make_simulator(cfg)
    result = sim.run(cfg.x0)
    # make_simulator streams the metrics with the settings RunResult would replay the log with
    # (the plant's delta_max, the default settle band, the config's settle_after): bit for bit
    # the same numbers, without two more passes over the log.
    return RunResult(result, cfg, scenario=scenario, label=label, metrics=result.metrics)


class RunResult(Trajectory):
    """A Trajectory (named numpy columns t, v, alpha, omega, theta, x0, y0, theta_c, z1r, z2r,
    e1, e2, s, delta_e, delta_e_cmd, sigma, regime, V, phihat_*; events; to_pandas/to_csv/to_npz)
    with the run's ``verdict`` ("tracked", "lost_tracking", "saturated", "tumbled", "diverged",
    "stalled", "failed"; "completed" for an open-loop run) and ``verdict_reason`` (in words),
    ``success`` (the verdict is tracked/completed), ``metrics`` (SI/radians, computed in C++),
    ``scenario``, ``config``, ``label``, ``controller_name`` (the law that ran). Columns a law
    does not define (s and V without a sliding variable) are NaN, listed in
    ``undefined_columns``."""

    config: _core.ScenarioConfig
    scenario: Scenario | None
    metrics: dict
    label: str
    controller_name: str
    closed_loop: bool
    delta_max: float
    undefined_columns: list
    verdict: str
    verdict_reason: str
    success: bool

    def __init__(self, result, config, scenario=None, label=None, controller_name=None, closed_loop=None,
                 metrics=None):
        """``metrics``: the run's own streamed ``_core.Metrics`` when the simulator was made by
        ``make_simulator(config)`` (the plant's delta_max, the 0.2 deg settle band, the config's
        settle_after); else (None) they are computed from the log with those settings."""
        super().__init__(result)
        from . import metrics as _metrics

        self.config = config
        self.scenario = scenario
        self.delta_max = config.plant_vehicle.delta_max
        kind = config.controller.kind
        self.controller_name = controller_name or kind.name
        self.closed_loop = (kind != _core.ControllerKind.open_loop) if closed_loop is None else bool(closed_loop)
        self.label = label or (scenario.name if scenario is not None else self.controller_name)
        self.undefined_columns = list(result.undefined_columns)
        m = metrics
        if m is None:
            m = _metrics._core_metrics(self, self.delta_max, 0.2, config.verdict.settle_after)
        self.metrics = _metrics._as_dict(m)
        v = _metrics._judge(m, self, config.verdict, self.closed_loop, config.options.v_min)
        self.verdict = v.name
        self.verdict_reason = v.reason
        self.success = bool(v.ok)
        warn_if_out_of_range(self.metrics["max_alpha"], config.model.hydrodynamics)

    def metadata(self) -> dict:
        """What the written files carry besides the columns: verdict, reason, status, scenario
        (name, source and the resolved TOML), controller, label, undefined columns, metrics (JSON)."""
        scen = self.scenario
        return {**super().metadata(), "scenario": scen.name if scen is not None else "",
                "scenario_source": (scen.source or "") if scen is not None else "",
                "controller": self.controller_name, "label": self.label,
                "undefined_columns": ",".join(self.undefined_columns),
                "metrics": json.dumps(self.metrics),
                "scenario_toml": scen.to_toml() if scen is not None else ""}

    def metrics_deg(self) -> dict:
        """The metrics with angles in degrees (keys renamed *_deg) for printing."""
        from . import metrics as _metrics

        return _metrics.to_degrees(self.metrics)

    def __repr__(self):
        return f"RunResult({self.label!r}, " + super().__repr__()[len("RunResult("):]


# ------------------------------------------------------------------------------------------------
DEFAULT_COMPARISON = ("adaptive_backstepping", "smc", "feedback_linearization")


def _controller_label(spec) -> str:
    if isinstance(spec, str):
        return spec
    extra = ", ".join(f"{k}={v}" for k, v in spec.items() if k != "type")
    return spec.get("type", "controller") + (f" ({extra})" if extra else "")


def compare_controllers(scenario_name="paper-fig3", controllers=DEFAULT_COMPARISON, overrides=None,
                        labels=None, **run_kwargs) -> dict:
    """Run one scenario with several controllers: each entry is a controller type
    ("smc") or a dict of [controller] settings ({"type": "adaptive_backstepping",
    "regressor": "scalar"}), merged into the scenario's [controller] table.
    Returns {label: RunResult} in the given order (plot with hsuv.plotting.plot_comparison)."""
    base = scenario_name if isinstance(scenario_name, Scenario) else load_scenario(scenario_name, overrides)
    if isinstance(scenario_name, Scenario) and overrides is not None:
        base = base.with_overrides(overrides)
    controllers = list(controllers)
    if not controllers:
        raise ValueError("compare_controllers needs at least one controller")
    labels = list(labels) if labels is not None else [_controller_label(c) for c in controllers]
    if len(labels) != len(controllers):
        raise ValueError("give one label per controller")
    out = {}
    for spec, label in zip(controllers, labels):
        ctrl = {"type": spec} if isinstance(spec, str) else dict(spec)
        res = base.with_overrides({"controller": ctrl}).run(**run_kwargs)
        res.label = label
        out[label] = res
    return out
