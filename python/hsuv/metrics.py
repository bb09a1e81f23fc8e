"""Run metrics (docs/scenarios.md): a thin wrapper of the C++ ``_core.compute_metrics`` (one source
of truth) for RunResults and Trajectories, conversion to degrees and a summary table.

Metrics (SI, radians) and how C++ computes them from the log:

- ``rms_e1``, ``max_e1``: time-weighted (trapezoid) RMS and max of |e1| = |theta - z1r| [rad];
  ``*_before`` / ``*_during`` / ``*_after`` split the run at the first nose_reaches_surface and
  tail_leaves_surface events (each interval goes to the segment of its midpoint).
- ``settling_time``: last time |e1| > settle band (0.2 deg by default), 0 if never [s].
- ``control_effort``: integral of delta_e^2 dt [rad^2 s]; ``chattering``: total variation of
  delta_e [rad]; ``time_saturated``: time with |delta_e| >= delta_max (the value held over each
  step) [s]; ``max_delta``: max |delta_e| [rad].
- ``exit_time``, ``exit_speed``: time and v at the CB crossing [s], [m/s] (NaN without one);
  ``t_final`` [s]; ``status`` (0 = success).
- The verdict's metrics: ``max_e1_settled`` (max |e1| from the settling window's start on, the
  ``[verdict] settle_after`` of the scenario) [rad], ``max_omega`` [rad/s], ``max_theta_error``
  (max |theta - theta_c|) [rad], ``non_finite`` (how many logged values are NaN/inf, leaving out
  the columns the law does not define, e.g. s and V of feedback linearisation).
- ``max_alpha``: max |alpha| [rad]; beyond 90 deg the flow meets the hull from the side or from
  behind, outside the range of the linear hydrodynamics (a RangeWarning says so).

``verdict(result)`` judges a run by these metrics (``_core.judge``, the same judge as the batch);
a RunResult carries it as ``verdict`` and ``verdict_reason``.
"""
from __future__ import annotations

import math

from . import _core

NAMES = tuple(_core.Metrics.names())
ANGLE_METRICS = ("rms_e1", "max_e1", "rms_e1_before", "max_e1_before", "rms_e1_during", "max_e1_during",
                 "rms_e1_after", "max_e1_after", "chattering", "max_delta", "max_e1_settled", "max_theta_error",
                 "max_alpha")
"""Metrics in radians (renamed *_deg by to_degrees); control_effort stays rad^2 s."""

UNITS = {"settling_time": "s", "control_effort": "rad^2 s", "time_saturated": "s", "exit_time": "s",
         "exit_speed": "m/s", "t_final": "s", "status": "", "max_omega": "rad/s", "non_finite": ""}
UNITS.update({n: "rad" for n in ANGLE_METRICS})


def _raw(result):
    """The C++ SimulationResult behind a RunResult/Trajectory (or the result itself)."""
    if isinstance(result, _core.SimulationResult):
        return result
    raw = getattr(result, "_result", None)
    if isinstance(raw, _core.SimulationResult):
        return raw
    raise ValueError("metrics need an hsuv RunResult, Trajectory or _core.SimulationResult")


def _core_metrics(result, delta_max, settle_band_deg, settle_after):
    if delta_max is None:
        delta_max = getattr(result, "delta_max", None)
        if delta_max is None:
            raise ValueError("give delta_max [rad] (a plain Trajectory does not know its elevator limit)")
    if settle_after is None:
        cfg = getattr(result, "config", None)
        settle_after = cfg.verdict.settle_after if cfg is not None else _core.VerdictBounds().settle_after
    return _core.compute_metrics(_raw(result), float(delta_max), math.radians(settle_band_deg), float(settle_after))


class MetricsDict(dict):
    """The metrics of a run: a dict whose KeyError for a missing name lists the names."""

    def __missing__(self, key):
        raise KeyError(f"no metric {key!r}; metrics are {', '.join(self)}")


def compute(result, delta_max: float | None = None, settle_band_deg: float = 0.2, settle_after=None) -> dict:
    """The metrics of a run as a dict (SI, radians). delta_max [rad]: the elevator limit for
    time_saturated (default: the run's own, for a RunResult; required otherwise). settle_after
    [s]: start of the window of max_e1_settled (default: the run's [verdict] settle_after)."""
    return _as_dict(_core_metrics(result, delta_max, settle_band_deg, settle_after))


def _as_dict(m) -> dict:
    """A ``_core.Metrics`` as the dict of ``compute`` (status and non_finite as ints)."""
    d = MetricsDict(m.to_dict())
    d["status"] = int(d["status"])
    d["non_finite"] = int(d["non_finite"])
    return d


def verdict(result, bounds=None, closed_loop: bool | None = None, delta_max: float | None = None,
            v_min: float | None = None):
    """The verdict of a run (a ``_core.Verdict``: ``name``, ``reason``, ``ok``) by the one C++
    judge. For a RunResult every argument defaults to the run's own (its [verdict] bounds, its
    controller, its elevator limit and v_min); a plain Trajectory needs ``delta_max`` and uses
    the default bounds, closed loop."""
    cfg = getattr(result, "config", None)
    if bounds is None:
        bounds = cfg.verdict if cfg is not None else _core.VerdictBounds()
    if closed_loop is None:
        closed_loop = getattr(result, "closed_loop", True)
    if v_min is None:
        v_min = cfg.options.v_min if cfg is not None else _core.SimulationOptions().v_min
    m = _core_metrics(result, delta_max, 0.2, bounds.settle_after)
    return _judge(m, result, bounds, closed_loop, v_min)


def _judge(m, result, bounds, closed_loop: bool, v_min: float):
    """``_core.judge`` of the metrics ``m`` (a ``_core.Metrics``) of ``result``."""
    return _core.judge(m, _raw(result).message, bounds, bool(closed_loop), float(v_min))


def to_degrees(metrics: dict) -> dict:
    """The same metrics with the angles in degrees, keys renamed ``<name>_deg``."""
    out = MetricsDict()
    for k, v in metrics.items():
        if k in ANGLE_METRICS:
            out[k + "_deg"] = math.degrees(v)
        else:
            out[k] = v
    return out


SUMMARY_COLUMNS = ("verdict", "max_e1_deg", "rms_e1_deg", "max_e1_before_deg", "max_e1_during_deg", "max_e1_after_deg",
                   "max_delta_deg", "time_saturated", "chattering_deg", "exit_time", "exit_speed", "status")


def summary_rows(results, labels=None, columns=SUMMARY_COLUMNS) -> list:
    """One dict per run: label + the metrics in degrees (``columns``, or all if None).
    results: a dict {label: result}, or a list of results (labels from ``labels`` or their
    ``.label``); a result is a RunResult or a metrics dict."""
    if isinstance(results, dict):
        labels = list(results) if labels is None else list(labels)
        results = list(results.values())
    else:
        results = list(results)
        if labels is None:
            labels = [getattr(r, "label", f"run {i}") for i, r in enumerate(results)]
    if len(labels) != len(results):
        raise ValueError("give one label per result")
    rows = []
    for label, r in zip(labels, results):
        m = to_degrees(r if isinstance(r, dict) else {"verdict": getattr(r, "verdict", ""), **r.metrics})
        keys = list(m) if columns is None else list(columns)
        rows.append({"label": label, **{k: m.get(k, math.nan) for k in keys}})
    return rows


def summary_table(results, labels=None, columns=SUMMARY_COLUMNS):
    """A pandas DataFrame (index: label) of the runs' metrics in degrees, or the list of row
    dicts when pandas is not installed."""
    rows = summary_rows(results, labels, columns)
    try:
        import pandas as pd
    except ImportError:
        return rows
    return pd.DataFrame(rows).set_index("label")


def format_table(results, labels=None, columns=SUMMARY_COLUMNS, fmt="{:.4g}") -> str:
    """The summary as a Markdown table (no pandas needed)."""
    rows = summary_rows(results, labels, columns)
    if not rows:
        return ""
    keys = list(rows[0])
    cells = [[str(r["label"])] + [fmt.format(r[k]) if isinstance(r[k], float) else str(r[k]) for k in keys[1:]]
             for r in rows]
    widths = [max(len(k), *(len(c[i]) for c in cells)) for i, k in enumerate(keys)]
    line = lambda vals: "| " + " | ".join(v.ljust(w) for v, w in zip(vals, widths)) + " |"  # noqa: E731
    out = [line(keys), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += [line(c) for c in cells]
    return "\n".join(out)
