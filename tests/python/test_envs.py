"""The gymnasium environment hsuv/WaterExitPitch-v0 (hsuv.envs): gymnasium's checker, the
observation against the model, seeding through hsuv's sampling, the endings, the law's own
commands replayed through the environment, and the vector environments."""
import math
import subprocess
import sys

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import hsuv  # noqa: E402
from hsuv import envs  # noqa: E402
from hsuv.uncertainty import parse_uncertainty  # noqa: E402

SCENARIO = "paper-fig3-physical"


def short(t_end):
    return hsuv.load_scenario(SCENARIO, overrides={"simulation.t_end": t_end})


def test_import_hsuv_does_not_import_gymnasium():
    code = "import sys, hsuv; hsuv.load_scenario('paper-fig2'); print('gymnasium' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_passes_gymnasium_env_checker():
    from gymnasium.utils.env_checker import check_env

    env = envs.WaterExitPitchEnv(scenario=short(1.0))
    check_env(env, skip_render_check=True)


def test_registered_id_makes_the_environment():
    env = gym.make(envs.ENV_ID, control_period=0.1)
    assert isinstance(env.unwrapped, envs.WaterExitPitchEnv)
    assert env.unwrapped.control_period == 0.1
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs) and info["t"] == 0.0


def test_spaces_are_the_scenarios_limits():
    env = envs.WaterExitPitchEnv()
    d = hsuv.load_scenario(SCENARIO).delta_max
    assert env.action_space.shape == (1,)
    np.testing.assert_allclose([env.action_space.low[0], env.action_space.high[0]], [-d, d], rtol=1e-7)
    assert env.observation_space.shape == (len(envs.OBSERVATION_NAMES),)
    assert env.max_episode_steps == 200  # t_end 10 s / 0.05 s


def test_observation_is_the_simulators_state():
    env = envs.WaterExitPitchEnv(randomize=False)
    env.reset(seed=0)
    for _ in range(60):  # 3 s: still under water, climbing
        obs, *_ = env.step(np.array([0.02], dtype=np.float32))
    sim = env.sim
    x = sim.state()
    t = sim.time()
    cfg = hsuv.load_scenario(SCENARIO).config
    v, alpha, omega, theta, x0 = x[:5]
    climb = sim.plant.derivatives(t, x, 0.02)[4]  # d x0/dt from the model
    depth = cfg.environment.x_s - x0
    expected = [theta - cfg.command.value(t), omega, v, alpha, depth, sim.plant.wetted_fraction(x), depth / climb]
    np.testing.assert_allclose(obs, np.float32(expected), rtol=1e-6, atol=1e-7)
    assert 0.0 < obs[6] < envs.TIME_TO_SURFACE_MAX


def test_seed_draws_the_plant_from_the_scenarios_uncertainty():
    scen = hsuv.load_scenario(SCENARIO)
    spread = parse_uncertainty(scen.uncertainty)
    env = envs.WaterExitPitchEnv()
    _, info = env.reset(seed=7)
    params = info["parameters"]
    assert sorted(params) == sorted(spread.names)
    # hsuv's own stream: episode 0 of seed 7 is run 0 of a Monte Carlo set with seed 7
    row = spread.sample(scen.config, 1, seed=7)[0]
    assert [params[n] for n in spread.names] == list(row)
    for name, value in params.items():  # within the table's +-20 %, and in the plant being flown
        nominal = scen.config.get_parameter(name)
        assert abs(value - nominal) <= 0.2 * abs(nominal) + 1e-12
        field = name.split(".")[1]
        assert getattr(env.sim.plant.vehicle, field) == pytest.approx(value, rel=1e-15)
    # episode 1 is run 1 of the same stream; another seed another plant
    _, info1 = env.reset()
    assert [info1["parameters"][n] for n in spread.names] == list(spread.sample(scen.config, 2, seed=7, start=1)[0])
    _, info2 = env.reset(seed=8)
    assert info2["parameters"] != params
    # and the Monte Carlo layer's runs 0, 1 of seed 7 are these plants
    from hsuv.montecarlo import MonteCarloPlan

    plan = MonteCarloPlan(SCENARIO, n=2, seed=7)
    assert plan.names == spread.names
    np.testing.assert_array_equal(plan.samples(), [[p[n] for n in spread.names] for p in (params, info1["parameters"])])


def test_same_seed_same_episode():
    def episode(seed):
        env = envs.WaterExitPitchEnv(scenario=short(2.0))
        obs, _ = env.reset(seed=seed)
        out, rewards = [obs], []
        rng = np.random.default_rng(0)
        done = False
        while not done:
            obs, r, term, trunc, _ = env.step(env.action_space.sample() * 0 + rng.uniform(-0.1, 0.1, 1))
            out.append(obs)
            rewards.append(r)
            done = term or trunc
        return np.array(out), np.array(rewards)

    a, ra = episode(3)
    b, rb = episode(3)
    c, _ = episode(4)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)
    assert not np.array_equal(a, c)


def test_saturated_elevator_tumbles_and_is_terminated_with_the_skipped_cost():
    env = envs.WaterExitPitchEnv(randomize=False)
    env.reset(seed=0)
    d = env.action_space.high
    steps, total = 0, 0.0
    while True:
        obs, r, term, trunc, info = env.step(d * 5.0)  # beyond the limit: clipped, full nose-down
        steps += 1
        total += r
        if term or trunc:
            break
    cfg = hsuv.load_scenario(SCENARIO).config
    assert term and not trunc
    assert info["t"] < cfg.options.t_end - 1.0
    assert abs(obs[0]) > cfg.verdict.max_theta_error or abs(obs[1]) > cfg.verdict.max_omega
    assert steps < env.max_episode_steps
    # the last reward carries the skipped steps at the tumble bounds: a tumble never pays
    worst = (cfg.verdict.max_theta_error / math.radians(1.0)) ** 2 + 0.01
    assert r < -worst * (cfg.options.t_end - info["t"]) / env.control_period * 0.99
    with pytest.raises(RuntimeError, match="reset"):
        env.step(d)


def test_truncated_at_t_end():
    env = envs.WaterExitPitchEnv(scenario=short(1.0), randomize=False, control_period=0.03)
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
        steps += 1
        if term or trunc:
            break
    assert trunc and not term
    assert info["t"] == pytest.approx(1.0, abs=1e-9)
    assert steps == math.ceil(1.0 / 0.03) == env.max_episode_steps  # the last period is cut at t_end


def test_the_laws_own_commands_reproduce_its_run():
    """Replaying, one control sample per env step, the commands the scenario's law gave in its
    own run flies that run again (the law's loop runs in C++; the environment's in Python)."""
    scen = hsuv.load_scenario(SCENARIO, overrides={"simulation.t_end": 3.0})
    ref = scen.run()
    dt = scen.config.options.dt
    cmd = ref["delta_e_cmd"]
    t_ref = ref["t"]
    assert np.allclose(np.diff(t_ref), dt)  # one row per RK4 step = per control sample
    env = envs.WaterExitPitchEnv(scenario=scen, randomize=False, control_period=dt, log=True)
    env.reset(seed=0)
    k = 0
    while True:
        _, _, term, trunc, _ = env.step(np.array([cmd[k]]))
        k += 1
        if term or trunc:
            break
    assert trunc and k == len(t_ref) - 1
    res = env.sim.result()
    theta = np.asarray(res.log)[:, res.columns.index("theta")]
    theta_ref = ref["theta"]
    assert np.max(np.abs(theta - theta_ref)) < 1e-9
    assert np.max(np.abs(np.asarray(res.log)[:, res.columns.index("e1")] - ref["e1"])) < 1e-9


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="control_period"):
        envs.WaterExitPitchEnv(control_period=0.0)
    with pytest.raises(ValueError, match="error_scale"):
        envs.WaterExitPitchEnv(error_scale=-1.0)
    with pytest.raises(TypeError, match="randomize"):
        envs.WaterExitPitchEnv(randomize="yes")
    env = envs.WaterExitPitchEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan]))
    with pytest.raises(ValueError, match="one elevator command"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="num_envs"):
        envs.make_sync_vector_env(0)


needs_vector_api = pytest.mark.skipif(not hasattr(gym.vector, "AutoresetMode"), reason="gymnasium < 1.0")


@needs_vector_api
def test_vector_env_equals_the_single_envs_and_autoresets_next_step():
    n, scen = 3, short(0.5)
    vec = envs.WaterExitPitchVectorEnv(n, scenario=scen)
    singles = [envs.WaterExitPitchEnv(scenario=scen) for _ in range(n)]
    obs, _ = vec.reset(seed=11)
    assert vec.observation_space.contains(obs)
    for i, env in enumerate(singles):
        o, info = env.reset(seed=11 + i)
        np.testing.assert_array_equal(obs[i], o)
        assert vec.parameters(i) == info["parameters"]
    rng = np.random.default_rng(5)
    ended = np.zeros(n, dtype=bool)
    for _ in range(vec._run.max_episode_steps):
        a = rng.uniform(-0.2, 0.2, (n, 1))
        obs, r, term, trunc, _ = vec.step(a)
        for i, env in enumerate(singles):
            o, ri, ti, tri, _ = env.step(a[i])
            np.testing.assert_array_equal(obs[i], o)
            assert (r[i], term[i], trunc[i]) == (ri, ti, tri)
        ended = term | trunc
    assert ended.all()
    # the next step starts episode 1 of each stream: reward 0, no ending, the first observation
    obs, r, term, trunc, info = vec.step(np.zeros((n, 1)))
    assert not term.any() and not trunc.any() and (r == 0).all() and (info["t"] == 0).all()
    for i, env in enumerate(singles):
        o, info_i = env.reset()
        np.testing.assert_array_equal(obs[i], o)
        assert vec.parameters(i) == info_i["parameters"]


@needs_vector_api
def test_sync_vector_env_factory_and_make_vec():
    sync = envs.make_sync_vector_env(2, scenario=short(0.2))
    native = envs.WaterExitPitchVectorEnv(2, scenario=short(0.2))
    a, _ = sync.reset(seed=2)
    b, _ = native.reset(seed=2)
    np.testing.assert_array_equal(a, b)
    for _ in range(3):
        u = np.full((2, 1), 0.05, dtype=np.float32)
        a, ra, *_ = sync.step(u)
        b, rb, *_ = native.step(u)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(ra, rb)
    with pytest.raises(ValueError, match="per sub-environment"):
        native.step(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="num_envs"):
        envs.WaterExitPitchVectorEnv(0)
    vec = gym.make_vec(envs.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, envs.WaterExitPitchVectorEnv)


def test_sigma_through_the_crossing_is_the_models_wetted_fraction():
    env = envs.WaterExitPitchEnv(randomize=False)
    obs, _ = env.reset(seed=0)
    seen = []
    for _ in range(200):
        obs, _, term, trunc, _ = env.step(np.clip([3.0 * obs[0] + 0.5 * obs[1]], -0.5, 0.5))
        x = env.sim.state()
        assert obs[5] == np.float32(env.sim.plant.wetted_fraction(x))
        assert obs[4] == np.float32(env.sim.plant.environment.x_s - x[4])
        seen.append(obs[5])
        if term or trunc:
            break
    assert trunc  # the PD law flies the whole run, through the exit into the air
    assert max(seen) == 1.0 and min(seen) == 0.0 and any(0.0 < s < 1.0 for s in seen)
