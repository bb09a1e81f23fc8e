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
range) can show rho ~ 0. Variance-based (Sobol) indices would catch that but need their own
sampling design (N (2 d + 2) runs of a Saltelli plan), not a table of an ordinary sweep.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["rank_correlations"]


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
