"""A run advanced step by step (Simulator.reset / step) against the same run in one call.
Mirrors tests/cpp/test_stepping.cpp."""
import math

import numpy as np
import pytest

from hsuv import _core

CASES = [("fig2", "rk4"), ("fig2", "dopri5"), ("fig3", "rk4"), ("fig3", "dopri5"), ("fig2", "dop853")]


def config(fig, integrator):
    cfg = _core.paper_fig2_config() if fig == "fig2" else _core.paper_fig3_config()
    o = cfg.options
    o.integrator = getattr(_core.IntegratorKind, integrator)
    cfg.options = o
    return cfg


def assert_identical(a, b):
    assert a.columns == b.columns
    assert a.log.shape == b.log.shape
    assert a.log.tobytes() == b.log.tobytes()  # bit for bit
    assert np.array(a.metrics.values()).tobytes() == np.array(b.metrics.values()).tobytes()
    assert [(e.name, e.t, tuple(e.state)) for e in a.events] == [(e.name, e.t, tuple(e.state)) for e in b.events]
    assert a.status == b.status and a.message == b.message
    assert (a.n_steps, a.n_rejected, a.n_rhs) == (b.n_steps, b.n_rejected, b.n_rhs)


def step_through(sim, x0, durations):
    """Steps with the durations (cycled) until the run ends; returns the final result and the rows the steps gave."""
    sim.reset(x0)
    rows, k = [], 0
    while True:
        s = sim.step(durations[k % len(durations)])
        k += 1
        assert s.t == sim.time()
        rows.append(s.rows)
        if s.done:
            assert s.status != _core.IntegrationStatus.in_progress
            assert sim.done()
            return sim.result(), np.vstack(rows)
        assert s.status == _core.IntegrationStatus.in_progress


@pytest.mark.parametrize("fig,integrator", CASES)
def test_run_in_steps_equals_one_run(fig, integrator):
    cfg = config(fig, integrator)
    sim = _core.make_simulator(cfg)
    whole = sim.run(cfg.x0)
    assert whole.ok(), whole.message
    stepped, rows = step_through(sim, cfg.x0, [0.0137, 0.0004, 0.001, 0.3333, 1e-7, 0.0, 0.25, 1.7, 0.0021])
    assert_identical(whole, stepped)
    assert rows.tobytes() == whole.log.tobytes()  # the steps' rows tile the log


@pytest.mark.parametrize("fig,integrator", CASES)
@pytest.mark.parametrize("offset", [0.0, -1e-12, 1e-12])
def test_cuts_at_surface_events_equal_one_run(fig, integrator, offset):
    cfg = config(fig, integrator)
    sim = _core.make_simulator(cfg)
    whole = sim.run(cfg.x0)
    cuts = [e.t + offset for e in whole.events]
    assert len(cuts) >= 3
    sim.reset(cfg.x0)
    for t_cut in cuts:
        if t_cut > sim.time():
            sim.step(t_cut - sim.time())
    while not sim.step(1.0).done:
        pass
    assert_identical(whole, sim.result())


def test_result_so_far_is_in_progress():
    cfg = config("fig2", "rk4")
    sim = _core.make_simulator(cfg)
    whole = sim.run(cfg.x0)
    sim.reset(cfg.x0)
    s = sim.step(2.0)
    assert not s.done and s.status.name == "in_progress"
    assert sim.time() == pytest.approx(2.0, abs=1e-12)
    part = sim.result()
    assert part.status.name == "in_progress" and not part.ok()
    assert "in progress" in part.message
    n = part.log.shape[0]
    assert n == 2000 and s.rows.shape == (2000, len(sim.columns))
    assert part.log.tobytes() == whole.log[:n].tobytes()
    state = sim.state()
    assert state[0] == whole.log[n, 1] and state[3] == whole.log[n, 4]
    assert len(sim.full_state()) == 8 + len(sim.controller_state_names)


def test_tumble_ends_the_run_and_refuses_further_steps():
    cfg = _core.paper_fig3_config()
    o = cfg.options
    o.omega_max = 0.05
    cfg.options = o
    sim = _core.make_simulator(cfg)
    whole = sim.run(cfg.x0)
    assert whole.status.name == "stopped_by_system"
    sim.reset(cfg.x0)
    while not (s := sim.step(0.1)).done:
        pass
    assert s.status.name == "stopped_by_system" and "tumbles" in s.message
    assert_identical(whole, sim.result())
    with pytest.raises(ValueError, match="the run has ended"):
        sim.step(0.1)
    sim.reset(cfg.x0)
    assert not sim.done() and sim.time() == 0.0


def test_bad_input_is_refused():
    cfg = config("fig2", "rk4")
    sim = _core.make_simulator(cfg)
    assert not sim.running
    with pytest.raises(ValueError, match="reset"):
        sim.step(0.1)
    with pytest.raises(ValueError, match="reset"):
        sim.result()
    sim.reset(cfg.x0)
    assert sim.running
    with pytest.raises(ValueError, match=r"duration.*>= 0.*-0\.5"):
        sim.step(-0.5)
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="duration"):
            sim.step(bad)
    with pytest.raises(ValueError, match="elevator.*finite"):
        sim.step(0.1, math.nan)
    with pytest.raises(ValueError, match="x0"):
        sim.reset([0.0, 0, 0, 0, -150, 0])
    assert sim.time() == 0.0


def test_external_elevator_is_the_open_loop_of_that_command():
    cfg = config("fig2", "rk4")
    o = cfg.options
    o.t_end = 3.0
    cfg.options = o
    elevator = 0.05
    sim = _core.make_simulator(cfg)
    sim.reset(cfg.x0)
    n = 0
    while not (s := sim.step(0.0125, elevator)).done:
        n += 1
        assert s.t == pytest.approx(0.0125 * n, abs=1e-12)  # lands on each interval's end
    r = sim.result()
    assert r.ok(), r.message
    cols = list(r.columns)
    assert np.all(r.log[:, cols.index("delta_e_cmd")] == elevator)
    assert np.all(r.log[:, cols.index("delta_e")] == elevator)
    # the open loop of the same elevator, sampled on the same 12.5 ms grid
    plant = _core.Model(cfg.plant_vehicle, cfg.environment, cfg.model)
    o.control_period = 0.0125
    ref = _core.Simulator(plant, _core.ElevatorSchedule.constant(elevator), cfg.reference, cfg.command,
                          cfg.perturbation, o).run(cfg.x0)
    assert ref.ok()
    for name in ("t", "v", "alpha", "omega", "theta", "x0", "y0"):
        np.testing.assert_allclose(r.log[:, cols.index(name)], ref.log[:, list(ref.columns).index(name)],
                                   rtol=1e-12, atol=1e-12)


def test_external_elevator_with_dopri5_holds_then_hands_back():
    cfg = config("fig2", "dopri5")
    sim = _core.make_simulator(cfg)
    sim.reset(cfg.x0)
    sim.step(0.5)
    t_hold = sim.time()
    held = sim.step(0.3, 10.0)  # saturated at delta_max
    assert sim.time() == t_hold + 0.3
    cols = list(sim.columns)
    assert held.rows.shape[0] > 3
    assert np.all(held.rows[:, cols.index("delta_e")] == cfg.plant_vehicle.delta_max)
    after = sim.step(0.2)
    assert np.all(after.rows[:, cols.index("delta_e_cmd")] != 10.0)
