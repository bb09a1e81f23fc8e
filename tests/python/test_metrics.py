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
