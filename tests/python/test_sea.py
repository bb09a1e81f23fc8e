"""Waves (docs/model.md, "Waves"): the hsuv.sea object and the [sea] table (validation naming the
field, bound and value), the spectrum an irregular sea reproduces, sea-state parameters for
sweeps, and a sea of zero height giving the still-water run bit for bit."""
import math

import numpy as np
import pytest

import hsuv
from hsuv import _core
from hsuv.scenario import Scenario, load_scenario


def test_sea_object_and_its_validation():
    s = hsuv.sea("jonswap", sea_state=4)
    assert isinstance(s, hsuv.Sea) and s.kind == _core.SeaKind.jonswap
    assert (s.height, s.period) == (1.88, 8.8)
    r = hsuv.sea("regular", height=1.0, period=6.0, phase_deg=90.0)
    assert r.phase == pytest.approx(math.pi / 2)
    with pytest.raises(ValueError, match=r"SeaState\.height.*>= 0.*-1"):
        hsuv.sea("jonswap", height=-1.0, period=8.0)
    with pytest.raises(ValueError, match=r"SeaState\.direction.*0\.5"):
        hsuv.sea("regular", height=1.0, period=6.0, direction=0.5)
    with pytest.raises(ValueError, match=r"SeaState\.height.*lambda / 7"):
        hsuv.sea("regular", height=10.0, period=3.0)
    with pytest.raises(ValueError, match=r"sea_state.*2, 3, \.\.\., 8.*12"):
        hsuv.sea("jonswap", sea_state=12)
    with pytest.raises(ValueError, match=r"kind must be one of"):
        hsuv.sea("jonswop", height=1.0)
    with pytest.raises(ValueError, match=r"unknown key"):
        hsuv.sea("jonswap", height=1.0, Hs=2.0)
    with pytest.raises(ValueError, match=r"SeaState\.components"):
        hsuv.sea("jonswap", height=1.0, components=0)
    with pytest.raises(ValueError, match=r"gamma must be 1"):
        hsuv.sea("pierson_moskowitz", height=1.0, gamma=3.3)
    with pytest.raises(ValueError, match=r"irregular sea"):
        hsuv.sea("regular", height=1.0, seed=3)


def test_environment_carries_the_sea_and_pickles():
    import pickle

    env = hsuv.Environment()
    assert not env.sea.active()
    env.sea = hsuv.sea("jonswap", sea_state=5)
    again = pickle.loads(pickle.dumps(env))
    assert again.sea == env.sea and again.sea.height == 3.25


def test_irregular_sea_reproduces_its_spectrum():
    """A 4-hour record: Hs = 4 std(eta) within 2 %, the peak of its periodogram (averaged over
    segments) at Tp, and the averaged periodogram close to the target density near the peak."""
    hs, tp = 1.88, 8.8
    field = hsuv.wave_field(hsuv.sea("jonswap", height=hs, period=tp, components=200, seed=11))
    dt = 0.25
    t = np.arange(0.0, 4 * 3600.0, dt)
    eta = field.surface(np.zeros_like(t), t)[0]
    assert 4.0 * eta.std() == pytest.approx(hs, rel=0.02)
    seg = int(512 / dt)  # 512 s segments: a frequency resolution of 0.0123 rad/s
    segs = eta[: len(eta) // seg * seg].reshape(-1, seg)
    window = np.hanning(seg)
    spec = np.mean(np.abs(np.fft.rfft(segs * window, axis=1)) ** 2, axis=0)
    omega = 2 * np.pi * np.fft.rfftfreq(seg, dt)
    density = spec * dt / (np.pi * (window ** 2).sum())  # one-sided, per rad/s
    peak = omega[np.argmax(density)]
    wp = 2 * np.pi / tp
    assert peak == pytest.approx(wp, rel=0.05)
    near = (omega > 0.8 * wp) & (omega < 1.4 * wp)
    target = np.array([_core.jonswap_density(w, hs, tp, 3.3) for w in omega[near]])
    m0_measured = np.trapezoid(density[near], omega[near])
    assert m0_measured == pytest.approx(np.trapezoid(target, omega[near]), rel=0.1)


def test_sea_table_in_scenario_files_round_trips():
    s = load_scenario("paper-fig3-sea4")
    sea = s.config.environment.sea
    assert sea.kind == _core.SeaKind.jonswap and (sea.height, sea.period) == (1.88, 8.8)
    assert s.config.get_parameter("sea.state") == 4.0
    again = Scenario(s.to_dict())
    assert again.config.environment.sea == sea
    with pytest.raises(ValueError, match=r"unknown key 'Tp' in section \[sea\]"):
        Scenario({"sea": {"kind": "jonswap", "height": 1.0, "Tp": 8.0}})
    with pytest.raises(ValueError, match=r"\[sea\].*SeaState\.period.*> 0.*-8"):
        Scenario({"sea": {"kind": "jonswap", "height": 1.0, "period": -8.0}})


def test_sea_state_parameter():
    cfg = load_scenario("paper-fig3-physical").config
    assert math.isnan(cfg.get_parameter("sea.state"))
    cfg.set_parameter("sea.state", 5.0)
    assert cfg.environment.sea.kind == _core.SeaKind.jonswap
    assert (cfg.environment.sea.height, cfg.environment.sea.period) == (3.25, 9.7)
    assert cfg.get_parameter("sea.state") == 5.0
    with pytest.raises(ValueError, match=r"sea\.state.*4\.5"):
        cfg.set_parameter("sea.state", 4.5)
    assert "sea.height" in _core.parameter_names() and "sea.state" in _core.parameter_names()


def test_zero_height_sea_is_the_still_water_run():
    calm = load_scenario("paper-fig3-physical", overrides=["simulation.t_end=9"])
    flat = Scenario({**calm.to_dict(), "sea": {"kind": "jonswap", "height": 0.0, "period": 8.0}})
    a, b = calm.run(), flat.run()
    assert np.array_equal(a.data, b.data, equal_nan=True)
    assert [e.t for e in a.events] == [e.t for e in b.events]


def test_sea_runs_take_the_lanes_engine_bit_for_bit():
    from hsuv.montecarlo import run_batch

    cfg = load_scenario("paper-fig3-sea4", overrides=["simulation.t_end=8"]).config
    names = ["sea.state", "sea.time_offset", "sea.seed"]
    values = np.array([[3.0, 10.0, 1.0], [4.0, 20.0, 2.0], [5.0, 300.0, 3.0], [4.0, 450.0, 9.0], [3.0, 5.0, 4.0]])
    out = run_batch(cfg, names, values, num_threads=2)
    assert out["engine"] == "lanes"  # the default engine choice takes the kernel for a sea
    scalar = run_batch(cfg, names, values, num_threads=1, engine="scalar")
    assert np.array_equal(out["metrics"], scalar["metrics"], equal_nan=True)
    assert np.array_equal(out["final_state"], scalar["final_state"], equal_nan=True)
    # each row is the single run of its config, bit for bit
    names_m = list(out["metric_names"])
    for i in range(len(values)):
        one = load_scenario("paper-fig3-sea4", overrides=["simulation.t_end=8"]).config
        for name, value in zip(names, values[i]):
            one.set_parameter(name, value)
        single = _core.make_simulator(one).run(one.x0).metrics.to_dict()
        for j, name in enumerate(names_m):
            a, b = out["metrics"][i, j], single[name]
            assert a == b or (np.isnan(a) and np.isnan(b)), (i, name, a, b)


def test_sea_seed_is_a_parameter():
    cfg = load_scenario("paper-fig3-sea4").config
    cfg.set_parameter("sea.seed", 12.0)
    assert cfg.environment.sea.seed == 12 and cfg.get_parameter("sea.seed") == 12.0
    for bad in (1.5, -1.0, 3e9):
        with pytest.raises(ValueError, match="sea.seed"):
            cfg.set_parameter("sea.seed", bad)


def test_strip_exit_in_a_jonswap_sea_runs_in_closed_loop():
    """The strip model takes a sea: the paper-fig3 sea-state-4 scenario with exit_model strip runs
    to its end through the exit with the hull's and the fins' events (located on the moving
    surface: tests/cpp/test_strip_sea.cpp), and the sea changes the run against the strip run in
    still water."""
    sea = load_scenario("paper-fig3-sea4", overrides=["model.exit_model=strip", "simulation.t_end=9"])
    still = Scenario({k: v for k, v in sea.to_dict().items() if k != "sea"})
    a, b = sea.run(), still.run()
    assert a.status == "success", a.status
    names = [e.name for e in a.events]
    for name in ("nose_reaches_surface", "cb_crosses_surface", "fins_leave_surface", "tail_leaves_surface"):
        assert name in names
    assert a.t[-1] == pytest.approx(9.0)
    assert not np.isnan(a.data).any()
    assert [e.t for e in a.events] != [e.t for e in b.events]
