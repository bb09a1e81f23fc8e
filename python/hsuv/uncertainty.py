"""Uncertainty specifications for Monte Carlo sweeps: a distribution for any named parameter of
the vehicle, the environment, the controller or the perturbation (``_core.parameter_names()``).

The format is the scenario TOML's ``[uncertainty]`` table (a scenario ships its own spread)::

    [uncertainty]
    sampling = "random"              # or "lhs", "sobol", "halton" (scipy.stats.qmc, over the whole set)
    [uncertainty.parameters]
    "plant.Cy_alpha" = { dist = "uniform", rel = 0.2 }          # nominal * (1 +/- 0.2)
    "plant.mz_alpha" = { dist = "uniform", low = 0.3, high = 0.5 }
    "plant.Jz"       = { dist = "normal", rel_sigma = 0.05 }    # or sigma = (absolute); mean = nominal;
                                                                # optional low / high: truncated
    "controller.k"   = { dist = "choice", values = [4.0, 8.0, 12.0] }

Relative spreads are relative to the scenario's nominal value (``cfg.get_parameter(name)``;
a parameter whose nominal is 0 has no relative spread: give ``low``/``high`` or ``sigma``).
``plant.<field>`` perturbs the true plant only (the controller keeps its nominal model);
``vehicle.<field>`` both.

A normal with ``rel_sigma`` keeps the sign of its mean (it is truncated at 0: a relative
error beyond -100 % is no longer the same parameter), so a positive mass or inertia never draws
negative; ``low`` / ``high`` truncate any normal explicitly.

Every distribution maps one uniform number u in (0, 1) per run and parameter (the inverse CDF;
scipy.stats for the normal). Random streams are keyed by (seed, run index): run i draws its u
from ``Generator(Philox(key=seed, counter=[0, 0, 0, i]))`` (counter-based, so the samples of run i
do not depend on how the runs are chunked or on which machine draws them). The quasi-random
designs (scipy.stats.qmc: LatinHypercube, Sobol, Halton, all scrambled) are generated for the
whole set from (seed, n) and sliced, so chunking does not change them either.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from . import _core
from ._validate import integer, number

__all__ = ["Uniform", "Normal", "Choice", "Uncertainty", "parse_uncertainty", "SAMPLING"]

SAMPLING = ("random", "lhs", "sobol", "halton")
"""random: independent draws per run; lhs: Latin hypercube (one run per stratum of every
parameter); sobol, halton: low-discrepancy sequences (Sobol is balanced for n a power of 2)."""
_MAX_SEED = 2**128 - 1
_DESIGN_SPAWN_KEY = (1,)  # the designs' stream: Philox seeded by SeedSequence(seed, spawn_key) (scipy spawns from it)
_U_MIN = 2.0**-54  # u is kept in [_U_MIN, 1 - _U_MIN]: the inverse CDF of a normal stays finite


def _scipy_stats():
    try:
        from scipy import stats
        from scipy.stats import qmc
    except ImportError:
        raise ImportError("sampling parameters needs scipy: pip install 'hsuv[sweep]' (or pip install scipy)") from None
    return stats, qmc


def _finite(name, key, value) -> float:
    return number(value, f"uncertainty of {name!r}: {key}")


def _non_negative(name, key, value) -> float:
    v = _finite(name, key, value)
    if v < 0.0:
        raise ValueError(f"uncertainty of {name!r}: {key} must be >= 0 (got {v!r}); a spread cannot be negative")
    return v


@dataclass(frozen=True)
class Uniform:
    """Uniform on [nominal (1 - rel), nominal (1 + rel)] (``rel``) or on [low, high]."""
    rel: float | None = None
    low: float | None = None
    high: float | None = None

    def bounds(self, nominal: float) -> tuple:
        if self.rel is not None:
            half = self.rel * abs(nominal)
            return nominal - half, nominal + half
        return self.low, self.high

    def transform(self, nominal: float, u: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds(nominal)
        if lo == hi:  # zero spread: exactly the nominal value
            return np.full(u.shape, lo)
        return lo + (hi - lo) * u

    def to_dict(self) -> dict:
        return {"dist": "uniform", "rel": self.rel} if self.rel is not None else \
            {"dist": "uniform", "low": self.low, "high": self.high}


@dataclass(frozen=True)
class Normal:
    """Normal around ``mean`` (default: the nominal value) with ``rel_sigma`` |nominal| or ``sigma``,
    truncated to [low, high] when given. With ``rel_sigma`` the default truncation keeps the sign
    of the mean (low = 0 for a positive mean, high = 0 for a negative one)."""
    rel_sigma: float | None = None
    sigma: float | None = None
    mean: float | None = None
    low: float | None = None
    high: float | None = None

    def scale(self, nominal: float) -> float:
        return self.rel_sigma * abs(nominal) if self.rel_sigma is not None else self.sigma

    def bounds(self, nominal: float) -> tuple:
        """The truncation interval (-inf, inf when none)."""
        mu = nominal if self.mean is None else self.mean
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high
        if self.rel_sigma is not None:
            if self.low is None and mu > 0:
                lo = 0.0
            if self.high is None and mu < 0:
                hi = 0.0
        return lo, hi

    def transform(self, nominal: float, u: np.ndarray) -> np.ndarray:
        mu = nominal if self.mean is None else self.mean
        s = self.scale(nominal)
        lo, hi = self.bounds(nominal)
        if s == 0.0:
            return np.full(u.shape, min(max(mu, lo), hi))
        stats, _ = _scipy_stats()
        u = np.clip(u, _U_MIN, 1.0 - _U_MIN)
        if math.isinf(lo) and math.isinf(hi):
            return mu + s * stats.norm.ppf(u)
        x = stats.truncnorm.ppf(u, (lo - mu) / s, (hi - mu) / s, loc=mu, scale=s)
        return np.clip(x, lo, hi)  # the inverse CDF may round a hair outside

    def to_dict(self) -> dict:
        d = {"dist": "normal"}
        d.update({"rel_sigma": self.rel_sigma} if self.rel_sigma is not None else {"sigma": self.sigma})
        for key in ("mean", "low", "high"):
            if getattr(self, key) is not None:
                d[key] = getattr(self, key)
        return d


@dataclass(frozen=True)
class Choice:
    """One of ``values`` with equal probability."""
    values: tuple = ()

    def transform(self, nominal: float, u: np.ndarray) -> np.ndarray:
        vals = np.asarray(self.values, dtype=float)
        idx = np.minimum((u * len(vals)).astype(np.int64), len(vals) - 1)
        return vals[idx]

    def to_dict(self) -> dict:
        return {"dist": "choice", "values": list(self.values)}


_DISTS = ("uniform", "normal", "choice")


def _parse_dist(name: str, spec) -> object:
    if isinstance(spec, (Uniform, Normal, Choice)):
        spec = spec.to_dict()
    if not isinstance(spec, Mapping):
        raise ValueError(f"uncertainty of {name!r} must be a table such as {{dist = \"uniform\", rel = 0.2}} "
                         f"(got {spec!r})")
    spec = dict(spec)
    dist = spec.pop("dist", None)
    if dist not in _DISTS:
        raise ValueError(f"uncertainty of {name!r}: dist must be one of uniform, normal, choice (got {dist!r})")
    keys = set(spec)
    if dist == "uniform":
        extra = keys - {"rel", "low", "high"}
        if extra:
            raise ValueError(f"uncertainty of {name!r}: unknown keys {sorted(extra)} for dist 'uniform' "
                             "(rel, or low and high)")
        if keys == {"rel"}:
            return Uniform(rel=_non_negative(name, "rel", spec["rel"]))
        if keys == {"low", "high"}:
            lo, hi = _finite(name, "low", spec["low"]), _finite(name, "high", spec["high"])
            if hi < lo:
                raise ValueError(f"uncertainty of {name!r}: high ({hi!r}) must be >= low ({lo!r})")
            return Uniform(low=lo, high=hi)
        raise ValueError(f"uncertainty of {name!r}: dist 'uniform' takes rel, or low and high (got {sorted(keys)})")
    if dist == "normal":
        extra = keys - {"rel_sigma", "sigma", "mean", "low", "high"}
        if extra:
            raise ValueError(f"uncertainty of {name!r}: unknown keys {sorted(extra)} for dist 'normal' "
                             "(rel_sigma or sigma, optional mean, low, high)")
        opt = {k: _finite(name, k, spec[k]) for k in ("mean", "low", "high") if k in spec}
        if "low" in opt and "high" in opt and opt["high"] <= opt["low"]:
            raise ValueError(f"uncertainty of {name!r}: high ({opt['high']!r}) must be > low ({opt['low']!r})")
        if ("rel_sigma" in keys) == ("sigma" in keys):
            raise ValueError(f"uncertainty of {name!r}: dist 'normal' takes exactly one of rel_sigma, sigma")
        if "rel_sigma" in keys:
            return Normal(rel_sigma=_non_negative(name, "rel_sigma", spec["rel_sigma"]), **opt)
        return Normal(sigma=_non_negative(name, "sigma", spec["sigma"]), **opt)
    # choice
    if keys != {"values"}:
        raise ValueError(f"uncertainty of {name!r}: dist 'choice' takes values = [...] only (got {sorted(keys)})")
    values = spec["values"]
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__") or len(values) == 0:
        raise ValueError(f"uncertainty of {name!r}: values must be a non-empty list")
    return Choice(values=tuple(_finite(name, "values[]", v) for v in values))


@dataclass(frozen=True)
class Uncertainty:
    """Distributions of named parameters and a sampling method (one of SAMPLING)."""
    parameters: dict = field(default_factory=dict)
    sampling: str = "random"

    def __post_init__(self):
        if self.sampling not in SAMPLING:
            raise ValueError(f"uncertainty sampling must be one of {', '.join(SAMPLING)} (got {self.sampling!r})")
        known = set(_core.parameter_names())
        parsed = {}
        for name, spec in dict(self.parameters).items():
            if name not in known:
                groups = sorted({n.split(".")[0] for n in known})
                close = [n for n in _core.parameter_names() if n.split(".")[-1] == str(name).split(".")[-1]]
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise ValueError(f"uncertainty: unknown parameter name {name!r}{hint}; names are "
                                 f"{', '.join(groups)}.<field> as listed by hsuv._core.parameter_names()")
            parsed[name] = _parse_dist(name, spec)
        object.__setattr__(self, "parameters", parsed)

    @property
    def names(self) -> list:
        return list(self.parameters)

    @property
    def whole_set(self) -> bool:
        """True when the samples are a design over the whole set of n runs (not per run)."""
        return self.sampling != "random"

    @classmethod
    def from_dict(cls, table: Mapping | None) -> "Uncertainty":
        """From the scenario's ``[uncertainty]`` table ({"sampling": ..., "parameters": {...}}),
        or a plain mapping {name: spec}."""
        if table is None:
            return cls()
        if not isinstance(table, Mapping):
            raise ValueError(f"an uncertainty specification is a table (got {type(table).__name__})")
        table = dict(table)
        if "parameters" in table or "sampling" in table:
            extra = set(table) - {"parameters", "sampling"}
            if extra:
                raise ValueError(f"[uncertainty] has unknown keys {sorted(extra)} (sampling, parameters)")
            params = table.get("parameters", {}) or {}
            if not isinstance(params, Mapping):
                raise ValueError("[uncertainty.parameters] must be a table of name = {dist = ...}")
            return cls(parameters=dict(params), sampling=table.get("sampling", "random"))
        return cls(parameters=table)

    def to_dict(self) -> dict:
        return {"sampling": self.sampling, "parameters": {n: d.to_dict() for n, d in self.parameters.items()}}

    def nominal(self, config) -> dict:
        return {n: float(config.get_parameter(n)) for n in self.parameters}

    def sample(self, config, n: int, seed: int = 0, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Samples of runs start..stop-1 of a set of n runs: a C-contiguous float64 array
        (stop - start, len(names)). Row i depends only on (seed, start + i) for "random", and on
        (seed, n, start + i) for the whole-set designs, never on the chunking."""
        n = integer(n, "n", lo=0)
        start = integer(start, "start", lo=0)
        stop = n if stop is None else integer(stop, "stop", lo=0)
        if not 0 <= start <= stop <= n:
            raise ValueError(f"runs {start}..{stop} are not within 0..{n}")
        seed = _check_seed(seed)
        names = self.names
        m = stop - start
        out = np.empty((m, len(names)), dtype=np.float64)
        if not names:
            return out
        u = (self._uniforms_random(seed, start, stop, len(names)) if self.sampling == "random"
             else self._uniforms_design(self.sampling, seed, n, len(names))[start:stop])
        nominal = self.nominal(config)
        for j, name in enumerate(names):
            out[:, j] = self.parameters[name].transform(nominal[name], u[:, j])
        return out

    @staticmethod
    def _uniforms_random(seed, start, stop, p):
        u = np.empty((stop - start, p))
        for k, i in enumerate(range(start, stop)):
            u[k] = np.random.Generator(np.random.Philox(key=seed, counter=[0, 0, 0, i])).random(p)
        return u

    @staticmethod
    def _uniforms_design(sampling, seed, n, p):
        """The (n, p) design of scipy.stats.qmc, scrambled from a stream of the seed of its own
        (a SeedSequence, which scipy needs to spawn the scrambling streams)."""
        _, qmc = _scipy_stats()
        rng = np.random.Generator(np.random.Philox(np.random.SeedSequence(seed, spawn_key=_DESIGN_SPAWN_KEY)))
        engine = {"lhs": qmc.LatinHypercube, "sobol": qmc.Sobol, "halton": qmc.Halton}[sampling]
        try:
            design = engine(d=p, rng=rng)
        except TypeError:  # scipy < 1.15 names it seed
            design = engine(d=p, seed=rng)
        if n == 0:
            return np.empty((0, p))
        with warnings.catch_warnings():  # Sobol for n not a power of 2: still a valid design (docs)
            warnings.filterwarnings("ignore", message=".*balance properties.*")
            return design.random(n)


def _check_seed(seed) -> int:
    return integer(seed, "seed", lo=0, hi=_MAX_SEED)


def parse_uncertainty(spec) -> Uncertainty:
    """An Uncertainty from None (no spread), an Uncertainty, or a dict (the [uncertainty] TOML
    table, or {name: spec}). ValueError for unknown names, negative spreads, bad tables."""
    if isinstance(spec, Uncertainty):
        return spec
    return Uncertainty.from_dict(spec)
