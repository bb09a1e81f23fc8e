"""hsuv: simulator and control toolkit for the water exit (the "catastrophic course") of a
high-speed underwater vehicle, after "Modeling and Adaptive Sliding Mode Control of the
Catastrophic Course of a High-speed Underwater Vehicle" (corrected: see docs/).

SI units and radians everywhere; degrees only where a name or docstring says so.
"""
from . import _core
from . import presets
from .params import DEG, Environment, Thrust, VehicleParams
from .model import Model, RangeWarning
from .simulate import simulate
from . import controllers
from .closed_loop import command, perturbation, reference_model, simulate_closed_loop
from .trajectory import PHASES, Trajectory
from . import metrics
from .scenario import RunResult, Scenario, list_scenarios, load_scenario
from .sea import Sea, sea, wave_field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # type checkers see the call; at run time the module itself is callable
    from .montecarlo import montecarlo
else:
    from . import montecarlo  # a module that is also callable: hsuv.montecarlo(scenario, n=...)
from .files import load_run

# Loaded on first use (module __getattr__ below); type checkers see them directly.
if TYPE_CHECKING:
    from .control_design import as_iosystem, linearize, trim
    from .tune import tune

    __version__: str
_LAZY = {"as_iosystem": "control_design", "linearize": "control_design", "trim": "control_design", "tune": "tune"}


def __getattr__(name: str):
    """The control-design and tuning functions load on first use (python-control and scipy later still),
    so `import hsuv` stays as fast as without them; so does `__version__` (importlib.metadata alone
    takes about 20 ms to import)."""
    if name == "__version__":
        globals()[name] = value = _version()
        return value
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib import import_module

    module = import_module(f".{_LAZY[name]}", __name__)
    # hsuv.tune is its module, callable like hsuv.montecarlo: importing hsuv.tune (which sets the
    # package's attribute to the module) then cannot shadow the function
    value = module if name == _LAZY[name] else getattr(module, name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY) | {"__version__"})


def _version() -> str:
    """One source: the version in pyproject.toml, read back from the installed package's metadata."""
    from importlib import metadata

    try:
        return metadata.version("hsuv")
    except metadata.PackageNotFoundError:  # pragma: no cover - imported from a source tree, not installed
        return "0+unknown"

__all__ = [
    "DEG", "PHASES", "Environment", "Model", "RangeWarning", "RunResult", "Scenario", "Sea", "Thrust", "Trajectory",
    "VehicleParams",
    "as_iosystem", "command", "controllers", "linearize", "list_scenarios", "load_run", "load_scenario", "metrics",
    "montecarlo", "perturbation", "presets", "reference_model", "sea", "simulate", "simulate_closed_loop", "trim", "tune",
    "wave_field",
]
