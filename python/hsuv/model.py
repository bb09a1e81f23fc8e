"""The plant: eq. (1) of the paper, corrected (docs/model.md, docs/errata.md), with the water exit
and the affine form / Lie derivatives of eqs. (2)-(4).

State order everywhere: x = [v, alpha, omega, theta, x0, y0] (m/s, rad, rad/s, rad, m, m);
x0 points up, the surface is x0 = x_s. Internally hsuv integrates body velocities
[v_x, v_y, omega, theta, x0, y0], which are regular at alpha = 0 and at any attitude.
"""
from __future__ import annotations

import copyreg
import math
import warnings

import numpy as np

from . import _core
from ._validate import InputTypeError, boolean, choice, integer, number
from .params import Environment, VehicleParams

# The choices are the C++ enums' own names (a new exit model is one enum value in C++).
EXIT_MODELS = dict(_core.ExitModel.__members__)
DENSITY_MODES = dict(_core.DensityMode.__members__)
HYDRODYNAMICS = dict(_core.Hydrodynamics.__members__)
_OPTIONS = _core.ModelOptions()  # the defaults of the C++ struct


class Model(_core.Model):
    """The vehicle model of eq. (1) with the water exit.

    Parameters
    ----------
    vehicle : VehicleParams (default: presets.torpedo_533())
    environment : Environment (default: Environment(), sea water and ISA air)
    exit_model : "wetted_length" (continuous, default), "switch" (the paper's sudden change,
        sigma 1 -> 0 when the CB crosses the surface; stateless methods read air when x0 > x_s)
        or "strip" (the hull as sections, each with its own immersion, and the elevator fins at
        their own station with their own water: docs/model.md, Strip theory)
    density : "physical" (rho follows sigma) or "paper" (water density throughout)
    hydrodynamics : "linear" (the paper's derivatives, small alpha; default) or "cross_flow"
        (normal force and moment over the whole circle of alpha: potential part in
        sin(alpha) cos(alpha), Allen-Perkins cross-flow drag; docs/model.md)
    kappa : share in [0, 1] of the shed added-mass momentum given back to the body (0 default,
        1 the paper's momentum form, 0.5 energy conserving)
    yc_inertia : add the rigid-body y_c coupling eq. (1) drops
    strip_sections : sections of the strip model (default 24, docs/model.md says why)
    strip_line_body : the strip model's line-body limit (line sections, equal added-mass shares,
        the elevator on the hull's sigma): the wetted_length model section by section, a check

    Methods (x in the public order, radians):
    ``derivatives(t, x, delta_e)`` x_dot (eq. 1); ``affine(t, x)`` -> (f, g) with
    x_dot = f + g delta_e (eq. 2); ``f3_g3(t, x)`` -> (L_f^2 h, L_g L_f h) for h = theta (eq. 4);
    ``lie_derivatives(t, x)``; ``wetted_fraction(x)``; ``regressor(x)`` d(x) and ``k3(x)`` with
    f3 = k3 . d (eq. 10); ``linearize(t, x, delta_e)`` -> (A, B), the exact Jacobians
    A = d x_dot / d x (6 x 6) and B = d x_dot / d delta_e (6,) by automatic differentiation of the
    same equations (docs/model.md, Linearisation).
    """

    def __init__(self, vehicle: VehicleParams | None = None, environment: Environment | None = None,
                 exit_model: str = _OPTIONS.exit_model.name, density: str = _OPTIONS.density.name,
                 kappa: float = _OPTIONS.kappa, yc_inertia: bool = _OPTIONS.yc_inertia,
                 hydrodynamics: str = _OPTIONS.hydrodynamics.name,
                 strip_sections: int = _OPTIONS.strip_sections, strip_line_body: bool = _OPTIONS.strip_line_body):
        options = _core.ModelOptions()
        options.exit_model = choice(exit_model, EXIT_MODELS, "exit_model")
        options.density = choice(density, DENSITY_MODES, "density")
        options.hydrodynamics = choice(hydrodynamics, HYDRODYNAMICS, "hydrodynamics")
        options.kappa = number(kappa, "kappa")
        options.yc_inertia = boolean(yc_inertia, "yc_inertia")
        options.strip_sections = integer(strip_sections, "strip_sections", lo=1, hi=4096)
        options.strip_line_body = boolean(strip_line_body, "strip_line_body")
        if vehicle is not None and not isinstance(vehicle, _core.VehicleParams):
            raise InputTypeError(f"vehicle must be a VehicleParams, got {type(vehicle).__name__}")
        if environment is not None and not isinstance(environment, _core.Environment):
            raise InputTypeError(f"environment must be an Environment, got {type(environment).__name__}")
        super().__init__(vehicle if vehicle is not None else VehicleParams(),
                         environment if environment is not None else Environment(), options)

    @property
    def exit_model(self) -> str:
        return self.options.exit_model.name

    @property
    def density(self) -> str:
        return self.options.density.name

    @property
    def hydrodynamics(self) -> str:
        return self.options.hydrodynamics.name

    @property
    def kappa(self) -> float:
        return self.options.kappa

    @property
    def yc_inertia(self) -> bool:
        return self.options.yc_inertia

    @property
    def strip_sections(self) -> int:
        return self.options.strip_sections

    @property
    def strip_line_body(self) -> bool:
        return self.options.strip_line_body

    def lie_derivatives(self, t: float, x) -> dict:
        """Lie derivatives of h = theta (eqs. 3-4): relative degree 2."""
        f, g = self.affine(t, x)
        return {"Lg_h": float(g[3]), "Lf_h": float(f[3]), "LgLf_h": float(g[2]), "Lf2_h": float(f[2])}

    def copy_with(self, **changes) -> "Model":
        """The same model with some constructor arguments changed."""
        kw = dict(vehicle=self.vehicle, environment=self.environment, exit_model=self.exit_model,
                  density=self.density, kappa=self.kappa, yc_inertia=self.yc_inertia,
                  hydrodynamics=self.hydrodynamics,
                  strip_sections=self.strip_sections, strip_line_body=self.strip_line_body)
        kw.update(changes)
        return Model(**kw)

    def __reduce__(self):
        return (Model, (self.vehicle, self.environment, self.exit_model, self.density, self.kappa, self.yc_inertia,
                        self.hydrodynamics,
                        self.strip_sections, self.strip_line_body))

    def __repr__(self):
        return (f"Model(exit_model={self.exit_model!r}, density={self.density!r}, kappa={self.kappa}, "
                f"yc_inertia={self.yc_inertia}, hydrodynamics={self.hydrodynamics!r})")


class RangeWarning(UserWarning):
    """A run went where its model does not hold (e.g. the linear hydrodynamics past 90 deg)."""


#: |alpha| beyond which the linear hydrodynamics do not hold: the flow meets the hull from the
#: side or from behind, where C_y^alpha alpha and m_z^alpha alpha are no forces (docs/model.md).
LINEAR_ALPHA_RANGE = math.pi / 2


def warn_if_out_of_range(max_alpha, hydrodynamics, runs: str | None = None) -> None:
    """A RangeWarning when a run under the linear hydrodynamics reached |alpha| > 90 deg
    (`max_alpha`: the run's largest |alpha| [rad], its ``max_alpha`` metric, streamed with the
    run whether or not it keeps a log; `hydrodynamics`: its option, enum or name; `runs`: which
    runs of a batch, for the message)."""
    name = getattr(hydrodynamics, "name", hydrodynamics)
    worst = float(max_alpha)
    if name != "linear" or not worst > LINEAR_ALPHA_RANGE:
        return
    warnings.warn(f"linear hydrodynamics outside their range: |alpha| reached {math.degrees(worst):.0f} deg "
                  f"(> {math.degrees(LINEAR_ALPHA_RANGE):.0f} deg){runs or ''}; hydrodynamics='cross_flow' holds at "
                  f"every attitude", RangeWarning, stacklevel=3)


# A bare _core.Model (what a law's .model returns) pickles as its constructor's arguments.
copyreg.pickle(_core.Model, lambda m: (_core.Model, (m.vehicle, m.environment, m.options)))


def nominal_model(config) -> Model:
    """The model a ScenarioConfig's law inverts: ``config.vehicle`` (no plant errors) in its
    environment and model options."""
    m = config.model
    return Model(config.vehicle, config.environment, exit_model=m.exit_model.name, density=m.density.name,
                 kappa=m.kappa, yc_inertia=m.yc_inertia, hydrodynamics=m.hydrodynamics.name,
                 strip_sections=m.strip_sections,
                 strip_line_body=m.strip_line_body)
