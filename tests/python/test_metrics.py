"""Run metrics (python/hsuv/metrics.py over the C++ compute_metrics) against independent NumPy
computations on real runs' logs."""
import math

import numpy as np
import pytest

import hsuv
from hsuv import metrics
from hsuv.scenario import load_scenario

DEG = math.pi / 180
trapz = getattr(np, "trapezoid", None) or np.trapz


@pytest.fixture(scope="module")
def fig3():
    return load_scenario("paper-fig3").run()


@pytest.fixture(scope="module")
def saturating():
    return load_scenario("exit-water-model").run()


def _segments(r):
    t_nose = r.event("nose_reaches_surface").t
    t_tail = r.event("tail_leaves_surface").t
    return t_nose, t_tail


def _rms(t, e):
    return math.sqrt(trapz(e * e, t) / (t[-1] - t[0]))


def test_rms_and_max_split_at_the_events(fig3):
    r, m = fig3, fig3.metrics
    t, e = r.t, r.e1
    t_nose, t_tail = _segments(r)
    # the log has rows exactly at the event times (the integrator stops there), so the
    # segments are [0, t_nose], [t_nose, t_tail], [t_tail, t_end]
    assert np.any(t == t_nose) and np.any(t == t_tail)
    before, during, after = t <= t_nose, (t >= t_nose) & (t <= t_tail), t >= t_tail
    assert m["rms_e1"] == pytest.approx(_rms(t, e), rel=1e-9)
    assert m["rms_e1_before"] == pytest.approx(_rms(t[before], e[before]), rel=1e-9)
    assert m["rms_e1_during"] == pytest.approx(_rms(t[during], e[during]), rel=1e-9)
    assert m["rms_e1_after"] == pytest.approx(_rms(t[after], e[after]), rel=1e-9)
    assert m["max_e1"] == pytest.approx(np.max(np.abs(e)))
    assert m["max_e1_before"] == pytest.approx(np.max(np.abs(e[t < t_nose])))
    assert m["max_e1_after"] == pytest.approx(np.max(np.abs(e[t > t_tail])))
    assert m["max_e1_during"] == pytest.approx(np.max(np.abs(e[(t >= t_nose) & (t <= t_tail)])))


def test_elevator_metrics(fig3):
    r, m = fig3, fig3.metrics
    d = r.delta_e
    assert m["chattering"] == pytest.approx(np.sum(np.abs(np.diff(d))), rel=1e-12)
    assert m["control_effort"] == pytest.approx(trapz(d * d, r.t), rel=1e-9)
    assert m["max_delta"] == pytest.approx(np.max(np.abs(d)))
    cb = r.event("cb_crosses_surface")
    assert m["exit_time"] == cb.t and m["exit_speed"] == cb.state[0]
    assert m["t_final"] == pytest.approx(10.0) and m["status"] == 0


def test_time_saturated_and_settling(saturating):
    r, m = saturating, saturating.metrics
    t, d = r.t, r.delta_e
    dmax = r.delta_max
    # the elevator is held over each step: row i's value acts on [t_i, t_{i+1}]
    sat = np.abs(d[:-1]) >= (1 - 1e-9) * dmax
    expected = np.sum(np.diff(t)[sat])
    assert expected > 1.0  # this run saturates for seconds
    assert m["time_saturated"] == pytest.approx(expected, rel=1e-9)
    band = 0.2 * DEG
    outside = np.abs(r.e1) > band
    assert m["settling_time"] == pytest.approx(t[outside][-1])
    # another band through the wrapper
    m2 = metrics.compute(r, settle_band_deg=200.0)
    assert m2["settling_time"] == 0.0


def test_wrapper_and_degrees(fig3):
    m = metrics.compute(fig3)  # delta_max from the RunResult
    assert m == fig3.metrics
    plain = hsuv.Trajectory(fig3._result)
    with pytest.raises(ValueError, match="delta_max"):
        metrics.compute(plain)
    assert metrics.compute(plain, delta_max=fig3.delta_max) == m
    d = metrics.to_degrees(m)
    assert d["max_e1_deg"] == pytest.approx(m["max_e1"] / DEG) and d["exit_time"] == m["exit_time"]
    assert "max_e1" not in d and d["control_effort"] == m["control_effort"]
    with pytest.raises(ValueError):
        metrics.compute(np.zeros(3), delta_max=1.0)


def test_summary_table(fig3, saturating):
    rows = metrics.summary_rows([fig3, saturating])
    assert [r["label"] for r in rows] == ["paper-fig3", "exit-water-model"]
    assert rows[1]["max_e1_deg"] > 5
    table = metrics.summary_table({"a": fig3, "b": saturating})
    pd = pytest.importorskip("pandas")
    assert isinstance(table, pd.DataFrame) and list(table.index) == ["a", "b"]
    assert table.loc["a", "max_e1_deg"] == pytest.approx(math.degrees(fig3.metrics["max_e1"]))
    text = metrics.format_table({"a": fig3})
    assert text.splitlines()[0].startswith("| label") and "max_e1_deg" in text
    with pytest.raises(ValueError, match="label"):
        metrics.summary_rows([fig3], labels=["a", "b"])


# --- one accumulator: streamed, replayed, metrics-only ------------------------------------------

def _numpy_metrics(raw, delta_max, settle_band, settle_after):
    """The metrics straight from a log with NumPy (trapezoid sums per segment, segments from the
    events; the CB crossing stands in for a missing nose or tail event)."""
    cols = {c: i for i, c in enumerate(raw.columns)}
    L = np.asarray(raw.log)
    t, e1, d = L[:, cols["t"]], L[:, cols["e1"]], L[:, cols["delta_e"]]
    first = lambda name: min((ev.t for ev in raw.events if ev.name == name), default=math.inf)  # noqa: E731
    t_cb = first("cb_crosses_surface")
    t_nose, t_tail = first("nose_reaches_surface"), first("tail_leaves_surface")
    if math.isfinite(t_cb):
        t_nose = t_cb if not math.isfinite(t_nose) else t_nose
        t_tail = t_cb if not math.isfinite(t_tail) else t_tail
    h = np.diff(t)
    mid = 0.5 * (t[1:] + t[:-1])
    sq = 0.5 * h * (e1[1:] ** 2 + e1[:-1] ** 2)
    seg_mid = np.where(mid < t_nose, 0, np.where(mid <= t_tail, 1, 2))
    seg_row = np.where(t < t_nose, 0, np.where(t <= t_tail, 1, 2))
    out = {"rms_e1": math.sqrt(sq.sum() / h.sum()), "max_e1": np.abs(e1).max()}
    for k, name in enumerate(("before", "during", "after")):
        span = h[seg_mid == k].sum()
        out[f"rms_e1_{name}"] = math.sqrt(sq[seg_mid == k].sum() / span) if span > 0 else 0.0
        out[f"max_e1_{name}"] = np.abs(e1[seg_row == k]).max() if np.any(seg_row == k) else 0.0
    out["control_effort"] = np.sum(0.5 * h * (d[1:] ** 2 + d[:-1] ** 2))
    out["chattering"] = np.abs(np.diff(d)).sum()
    out["time_saturated"] = h[np.abs(d[:-1]) >= (1 - 1e-9) * delta_max].sum()
    out["max_delta"] = np.abs(d).max()
    outside = np.abs(e1) > settle_band
    out["settling_time"] = t[outside][-1] if outside.any() else 0.0
    out["max_e1_settled"] = np.abs(e1[t >= min(settle_after, t[-1])]).max()
    out["max_omega"] = np.abs(L[:, cols["omega"]]).max()
    out["max_theta_error"] = np.abs(L[:, cols["theta"]] - L[:, cols["theta_c"]]).max()
    out["max_alpha"] = np.abs(L[:, cols["alpha"]]).max()
    out["t_final"] = t[-1]
    return out


def _bitwise_equal(a: dict, b: dict):
    for k in a:
        assert (a[k] == b[k]) or (math.isnan(a[k]) and math.isnan(b[k])), (k, a[k], b[k])


@pytest.mark.parametrize("name", hsuv.list_scenarios())
def test_streamed_replayed_and_metrics_only_agree(name):
    """A run's streamed metrics (SimulationResult.metrics), the replay of its log
    (compute_metrics) and a metrics-only run (no log) are the same bits, and match NumPy."""
    cfg = load_scenario(name).config
    full = hsuv._core.make_simulator(cfg).run(cfg.x0)
    band, after, dmax = 0.2 * DEG, cfg.verdict.settle_after, cfg.plant_vehicle.delta_max
    streamed = full.metrics.to_dict()
    _bitwise_equal(streamed, hsuv._core.compute_metrics(full, dmax, band, after).to_dict())
    cfg.options.log = hsuv._core.LogMode.metrics_only
    lean = hsuv._core.make_simulator(cfg).run(cfg.x0)
    assert lean.log.shape[0] == 0 and full.log.shape[0] > 1000
    assert [e.name for e in lean.events] == [e.name for e in full.events]
    _bitwise_equal(streamed, lean.metrics.to_dict())
    assert np.array_equal(lean.metrics.final_state, full.metrics.final_state)
    expected = _numpy_metrics(full, dmax, band, after)
    for k, v in expected.items():
        assert streamed[k] == pytest.approx(v, rel=1e-10, abs=1e-15), k


@pytest.mark.parametrize("name", hsuv.list_scenarios())
def test_a_run_result_keeps_the_streamed_metrics_and_judges_them_as_a_replay(name):
    """Scenario.run() takes the run's streamed metrics (no replay of the log): the same bits
    and the same verdict as metrics.compute / metrics.verdict of its log, also with a
    settle_after of its own."""
    scen = load_scenario(name, overrides={"verdict.settle_after": 1.25})
    res = scen.run()
    assert res.config.verdict.settle_after == 1.25
    _bitwise_equal(res.metrics, metrics.compute(res))
    assert type(res.metrics["status"]) is int and type(res.metrics["non_finite"]) is int
    v = metrics.verdict(res)
    assert (res.verdict, res.verdict_reason, res.success) == (v.name, v.reason, bool(v.ok))


def test_metrics_only_is_a_simulation_option():
    opts = hsuv._core.SimulationOptions()
    assert opts.log == hsuv._core.LogMode.full
    with pytest.raises((TypeError, ValueError)):
        opts.log = "everything"
