"""Parameter structs (SPEC section 2), bound from C++: one source of truth for the defaults.

`VehicleParams`, `Environment` and `Thrust` are the C++ structs themselves: SI units, radians.
This module adds what Python users expect of them: pickling (for multiprocessing and Dask),
`to_dict()` / `from_dict()` (for config files), equality and a readable repr.
"""
from __future__ import annotations

import copyreg
import math

from . import _core

VehicleParams = _core.VehicleParams
Environment = _core.Environment
Thrust = _core.Thrust

VEHICLE_FIELDS = (
    "m", "L", "d", "S", "V", "Jz", "xc", "yc",
    "lambda11", "lambda22", "lambda26", "lambda66",
    "Cx", "Cy_alpha", "Cy_delta", "Cy_omega", "mz_alpha", "mz_delta", "mz_omega",
    "delta_max", "delta_rate_max", "actuator_tau",
)
ENVIRONMENT_FIELDS = ("rho_water", "rho_air", "g", "x_s")


def thrust_to_dict(thrust: Thrust) -> dict:
    kind = thrust.kind.name
    if kind == "constant":
        return {"type": "constant", "T0": thrust.T0}
    if kind == "ramp":
        return {"type": "ramp", "T0": thrust.T0, "rate": thrust.rate}
    return {"type": "table", "times": list(thrust.times), "values": list(thrust.values)}


def thrust_from_dict(d) -> Thrust:
    """A thrust from a number (constant, N) or a dict {"type": "constant"|"ramp"|"table", ...}."""
    if isinstance(d, Thrust):
        return d
    if isinstance(d, (int, float)):
        return Thrust.constant(float(d))
    if not isinstance(d, dict):
        raise ValueError(f"thrust must be a number or a table {{type = ...}}, got {d!r}")
    kind = d.get("type", "constant")
    unknown = set(d) - {"type", "T0", "rate", "times", "values"}
    if unknown:
        raise ValueError(f"thrust: unknown field(s) {sorted(unknown)}")
    if kind == "constant":
        return Thrust.constant(float(d["T0"]))
    if kind == "ramp":
        return Thrust.ramp(float(d.get("T0", 0.0)), float(d["rate"]))
    if kind == "table":
        return Thrust.table([float(t) for t in d["times"]], [float(v) for v in d["values"]])
    raise ValueError(f"thrust.type must be 'constant', 'ramp' or 'table', got {kind!r}")


def vehicle_to_dict(v: VehicleParams) -> dict:
    d = {f: getattr(v, f) for f in VEHICLE_FIELDS}
    d["thrust"] = thrust_to_dict(v.thrust)
    return d


def vehicle_from_dict(d: dict, base: VehicleParams | None = None) -> VehicleParams:
    """A VehicleParams from a dict of fields (missing fields keep `base`, default torpedo_533)."""
    v = VehicleParams()
    if base is not None:
        for f in VEHICLE_FIELDS:
            setattr(v, f, getattr(base, f))
        v.thrust = base.thrust
    for key, value in d.items():
        if key == "thrust":
            v.thrust = thrust_from_dict(value)
        elif key in VEHICLE_FIELDS:
            setattr(v, key, float(value))
        else:
            raise ValueError(f"vehicle: unknown field {key!r}; fields are {', '.join(VEHICLE_FIELDS)}, thrust")
    return v


def environment_to_dict(e: Environment) -> dict:
    return {f: getattr(e, f) for f in ENVIRONMENT_FIELDS}


def environment_from_dict(d: dict, base: Environment | None = None) -> Environment:
    e = Environment()
    if base is not None:
        for f in ENVIRONMENT_FIELDS:
            setattr(e, f, getattr(base, f))
    for key, value in d.items():
        if key not in ENVIRONMENT_FIELDS:
            raise ValueError(f"environment: unknown field {key!r}; fields are {', '.join(ENVIRONMENT_FIELDS)}")
        setattr(e, key, float(value))
    return e


def _copy_vehicle(v: VehicleParams) -> VehicleParams:
    return vehicle_from_dict({}, v)


def _vehicle_eq(a, b):
    return isinstance(b, VehicleParams) and vehicle_to_dict(a) == vehicle_to_dict(b)


def _environment_eq(a, b):
    return isinstance(b, Environment) and environment_to_dict(a) == environment_to_dict(b)


def _fmt(d: dict) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in d.items())


VehicleParams.to_dict = vehicle_to_dict
VehicleParams.from_dict = staticmethod(vehicle_from_dict)
VehicleParams.copy = _copy_vehicle
VehicleParams.__eq__ = _vehicle_eq
VehicleParams.__hash__ = None
VehicleParams.__repr__ = lambda self: f"VehicleParams({_fmt(vehicle_to_dict(self))})"
Environment.to_dict = environment_to_dict
Environment.from_dict = staticmethod(environment_from_dict)
Environment.__eq__ = _environment_eq
Environment.__hash__ = None
Environment.__repr__ = lambda self: f"Environment({_fmt(environment_to_dict(self))})"
Thrust.to_dict = thrust_to_dict
Thrust.__repr__ = lambda self: f"Thrust({_fmt(thrust_to_dict(self))})"

copyreg.pickle(VehicleParams, lambda v: (vehicle_from_dict, (vehicle_to_dict(v),)))
copyreg.pickle(Environment, lambda e: (environment_from_dict, (environment_to_dict(e),)))
copyreg.pickle(Thrust, lambda t: (thrust_from_dict, (thrust_to_dict(t),)))


DEG = math.pi / 180.0
