"""Global sensitivity of a Monte Carlo table: rank correlations of each sampled parameter with a
metric (scipy, the ``hsuv[sweep]`` extra).

- Spearman's rho: the correlation of the ranks (any monotonic effect, the other parameters as
  noise).
- PRCC, the partial rank correlation coefficient: the correlation of the ranks after the linear
  effect of the other parameters' ranks is removed from both (the effect of one parameter with the
  others held, as far as ranks can tell).

Both use every run with a finite metric, whatever the sampling (random, LHS, Sobol, Halton), so
a few hundred runs give a clear ordering where a binned two-parameter map is mostly empty cells.
They measure monotonic effects: a parameter that acts non-monotonically (an optimum inside its
range) can show rho ~ 0.

- ``sobol_indices(scenario, metric)``: variance-based first-order and total Sobol indices
  (``scipy.stats.sobol_indices``, Saltelli 2010), which also catch non-monotonic effects and
  interactions. They need their own sampling plan, n (d + 2) runs for d parameters, run here
  through the C++ batch; the table of an ordinary sweep cannot be used for them.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["rank_correlations", "sobol_indices"]


def _scipy_stats():
    try:
        from scipy import stats
    except ImportError:
        raise ImportError("sensitivity indices need scipy: pip install 'hsuv[sweep]' (or pip install scipy)") from None
    return stats


def _ranks(a: np.ndarray) -> np.ndarray:
    return _scipy_stats().rankdata(a, axis=0)


def rank_correlations(df, metric: str = "rms_e1", parameters=None):
    """A DataFrame indexed by parameter with columns spearman, spearman_p, prcc, prcc_p and n
    (runs used), sorted by |prcc| (largest first). parameters: default the sampled parameters
    (``df.attrs["nominal"]``). Parameters without spread (one value over the runs) get NaN.
    ValueError for a metric or parameter the table does not have."""
    import pandas as pd

    stats = _scipy_stats()
    params = list(df.attrs.get("nominal", {}) if parameters is None else parameters)
    for c in [metric] + params:
        if c not in df.columns:
            raise ValueError(f"the table has no column {c!r}; sampled parameters are "
                             f"{', '.join(df.attrs.get('nominal', {})) or 'none'}")
    y = df[metric].to_numpy(dtype=float)
    x = df[params].to_numpy(dtype=float) if params else np.empty((len(df), 0))
    ok = np.isfinite(y) & np.all(np.isfinite(x), axis=1)
    y, x = y[ok], x[ok]
    n = int(ok.sum())
    varied = [j for j in range(x.shape[1]) if n > 2 and np.ptp(x[:, j]) > 0]
    rows = {p: dict(spearman=math.nan, spearman_p=math.nan, prcc=math.nan, prcc_p=math.nan, n=n) for p in params}
    if varied and np.ptp(y) > 0:
        rx, ry = _ranks(x[:, varied]), _ranks(y)
        k = len(varied)
        ones = np.ones((n, 1))
        for col, j in enumerate(varied):
            rho, p_rho = stats.spearmanr(x[:, j], y)
            # PRCC: residuals of the ranks after a least-squares fit on the other ranks
            others = np.hstack([ones, np.delete(rx, col, axis=1)])
            res_x = rx[:, col] - others @ np.linalg.lstsq(others, rx[:, col], rcond=None)[0]
            res_y = ry - others @ np.linalg.lstsq(others, ry, rcond=None)[0]
            denom = math.sqrt(float(res_x @ res_x) * float(res_y @ res_y))
            r = float(res_x @ res_y) / denom if denom > 0 else math.nan
            dof = n - 2 - (k - 1)
            if dof > 0 and math.isfinite(r) and abs(r) < 1:
                t = r * math.sqrt(dof / (1.0 - r * r))
                p_r = float(2.0 * stats.t.sf(abs(t), dof))
            else:
                p_r = 0.0 if math.isfinite(r) and abs(r) >= 1 else math.nan
            rows[params[j]].update(spearman=float(rho), spearman_p=float(p_rho), prcc=r, prcc_p=p_r)
    out = pd.DataFrame.from_dict(rows, orient="index", columns=["spearman", "spearman_p", "prcc", "prcc_p", "n"])
    out.index.name = "parameter"
    out.attrs["metric"] = metric
    return out.reindex(out["prcc"].abs().sort_values(ascending=False, na_position="last").index)


class _ParameterDistribution:
    """One uncertain parameter as scipy.stats.sobol_indices wants it: a ``ppf`` from u in (0, 1)."""

    def __init__(self, dist, nominal):
        self.dist, self.nominal = dist, nominal

    def ppf(self, u):
        return self.dist.transform(self.nominal, np.asarray(u, dtype=float))


def sobol_indices(scenario, metric: str = "rms_e1", uncertainty=None, n: int = 256, seed: int = 0,
                  num_threads=None, engine: str = "auto", overrides=None, confidence_level: float | None = 0.95):
    """First-order and total Sobol indices of a metric for the uncertain parameters of a scenario
    (its [uncertainty] table unless ``uncertainty`` is given): a DataFrame indexed by parameter
    with first_order, total_order and, with ``confidence_level``, bootstrap intervals
    (first_order_low/high, total_order_low/high; NaN where the bootstrap is degenerate, as for a
    parameter without any effect). Runs n (d + 2) simulations (n a power of 2).
    The indices are reproducible for a seed; the intervals are scipy's BCa bootstrap, which draws
    its resamples from a stream of its own, so they vary slightly between calls. ValueError when a run fails or its metric is not finite (the
    indices of a metric with holes are undefined), naming the first such run."""
    import pandas as pd

    from . import _core
    from .montecarlo import MonteCarloPlan, run_batch

    stats = _scipy_stats()
    if not hasattr(stats, "sobol_indices"):
        raise ImportError("Sobol indices need scipy >= 1.11 (scipy.stats.sobol_indices)")
    plan = MonteCarloPlan(scenario, uncertainty, n=0, seed=seed, overrides=overrides)
    names = plan.names
    if not names:
        raise ValueError("Sobol indices need at least one uncertain parameter")
    if metric not in _core.Metrics.names():
        raise ValueError(f"unknown metric {metric!r}; metrics are {', '.join(_core.Metrics.names())}")
    dists = [_ParameterDistribution(plan.uncertainty.parameters[p], plan.nominal[p]) for p in names]
    runs = {"count": 0}

    def func(x):  # x: (d, N) -> (1, N)
        out = run_batch(plan.config, names, np.ascontiguousarray(x.T), num_threads=num_threads, engine=engine)
        y = out["metrics"][:, list(out["metric_names"]).index(metric)]
        bad = np.flatnonzero((np.asarray(out["status"]) == _core.kBatchRunFailed) | ~np.isfinite(y))
        if bad.size:
            i = int(bad[0])
            params = ", ".join(f"{p} = {v:.6g}" for p, v in zip(names, x[:, i]))
            msg = out["messages"][i] if len(out["messages"]) > i else ""
            raise ValueError(f"Sobol indices: {bad.size} of {y.size} runs give no finite {metric} (first: {params}"
                             f"{'; ' + msg if msg else ''})")
        runs["count"] += y.size
        return y[None, :]

    rng = np.random.default_rng(np.random.SeedSequence(_check_seed(seed), spawn_key=(2,)))
    try:
        res = stats.sobol_indices(func=func, n=n, dists=dists, rng=rng)
    except TypeError:  # scipy < 1.15 names it random_state
        res = stats.sobol_indices(func=func, n=n, dists=dists, random_state=rng)
    table = {"first_order": np.atleast_1d(res.first_order), "total_order": np.atleast_1d(res.total_order)}
    if confidence_level is not None:
        import warnings

        with warnings.catch_warnings():  # a parameter without effect: degenerate, its interval NaN
            warnings.simplefilter("ignore")
            ci = res.bootstrap(confidence_level=confidence_level, n_resamples=999)
        for key in ("first_order", "total_order"):
            interval = getattr(ci, key).confidence_interval
            table[f"{key}_low"], table[f"{key}_high"] = np.atleast_1d(interval.low), np.atleast_1d(interval.high)
    out = pd.DataFrame(table, index=pd.Index(names, name="parameter"))
    out.attrs.update(metric=metric, n=int(n), runs=runs["count"], seed=int(seed))
    return out.sort_values("total_order", ascending=False)


def _check_seed(seed):
    from .uncertainty import _check_seed as check

    return check(seed)
