"""Gymnasium environments on the step API of the simulator (docs/gym.md).

``hsuv/WaterExitPitch-v0``: fly the pitch channel of a scenario's vehicle through the water exit,
one elevator command per control period. Importing this module registers it (gymnasium also
finds it through the ``gymnasium.envs`` entry point hsuv declares); ``import hsuv`` alone never
imports gymnasium (``pip install 'hsuv[gym]'``).

* :class:`WaterExitPitchEnv`: one run (a ``gymnasium.Env``).
* :class:`WaterExitPitchVectorEnv`: N runs stepped together in one loop, numpy observations,
  the next-step autoreset of gymnasium's vector API (a ``gymnasium.vector.VectorEnv``).
* :func:`make_sync_vector_env`: N :class:`WaterExitPitchEnv` in a ``gymnasium.vector.SyncVectorEnv``.
"""
from __future__ import annotations

import math

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError:  # pragma: no cover - depends on the installation
    raise ImportError("hsuv.envs needs gymnasium: pip install 'hsuv[gym]' (or pip install gymnasium)") from None

from . import _core
from ._validate import boolean, integer, number
from .scenario import Scenario, load_scenario
from .uncertainty import Uncertainty, parse_uncertainty

__all__ = ["ENV_ID", "OBSERVATION_NAMES", "WaterExitPitchEnv", "WaterExitPitchVectorEnv", "make_sync_vector_env",
           "register_envs"]

ENV_ID = "hsuv/WaterExitPitch-v0"
OBSERVATION_NAMES = ("pitch_error", "omega", "v", "alpha", "depth", "sigma", "time_to_surface")
"""The observation's components: theta - theta_c [rad], pitch rate [rad/s], speed [m/s], angle of
attack [rad], depth of the centre of buoyancy below the surface x_s - x0 [m] (negative above it),
wetted fraction [-], time to surface [s] (depth / climb rate, capped at TIME_TO_SURFACE_MAX)."""
TIME_TO_SURFACE_MAX = 100.0
"""Cap of the time-to-surface estimate [s]: also its value while the vehicle does not climb."""
_SEED_MAX = 2**63


def _observation_space() -> spaces.Box:
    inf = np.inf
    low = np.array([-inf, -inf, -inf, -inf, -inf, 0.0, 0.0], dtype=np.float32)
    high = np.array([inf, inf, inf, inf, inf, 1.0, TIME_TO_SURFACE_MAX], dtype=np.float32)
    return spaces.Box(low, high, dtype=np.float32)


class _Run:
    """What the single and the vector environment share: the scenario, its spread, and one run of it
    (a Simulator) with the observation, reward and ending rules."""

    def __init__(self, scenario, control_period, error_scale, effort_weight, randomize, uncertainty, log):
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self.base = _core.copy_config(self.scenario.config)
        self.control_period = number(control_period, "control_period [s]", lo=0.0, lo_open=True)
        self.error_scale = number(error_scale, "error_scale [rad]", lo=0.0, lo_open=True)
        self.effort_weight = number(effort_weight, "effort_weight", lo=0.0)
        randomize = boolean(randomize, "randomize")
        if not boolean(log, "log"):  # the environment reads the state, not the log: no rows to grow and copy per step
            self.base.options.log = _core.LogMode.metrics_only
        spec = self.scenario.uncertainty if uncertainty is None else uncertainty
        spread = parse_uncertainty(spec)
        # one run per episode: the per-run random stream (a whole-set design needs the set's size)
        self.uncertainty = Uncertainty(parameters=spread.parameters, sampling="random") if randomize \
            else Uncertainty()
        self.delta_max = float(self.base.plant_vehicle.delta_max)
        self.max_theta_error = float(self.base.verdict.max_theta_error)
        self.max_omega = float(self.base.verdict.max_omega)
        self.t_end = float(self.base.options.t_end)
        self.x_s = float(self.base.environment.x_s)
        self.command = self.base.command
        self.max_episode_steps = int(math.ceil(self.t_end / self.control_period - 1e-9))
        # the cost of a step at the tumble bounds: what each step an early end skips costs the agent,
        # so ending a run by tumbling never pays
        self.worst_step_cost = (self.max_theta_error / self.error_scale) ** 2 + self.effort_weight

    def sample(self, seed: int, episode: int) -> dict:
        """The parameters of episode `episode` of the stream `seed`: run `episode` of hsuv's own
        sampling (the same numbers as run `episode` of a Monte Carlo set with that seed)."""
        names = self.uncertainty.names
        if not names:
            return {}
        row = self.uncertainty.sample(self.base, episode + 1, seed=seed, start=episode)[0]
        return {name: float(value) for name, value in zip(names, row)}

    def start(self, parameters: dict):
        cfg = _core.copy_config(self.base)
        for name, value in parameters.items():
            cfg.set_parameter(name, value)
        sim = _core.make_simulator(cfg)
        sim.reset(cfg.x0)
        return sim, sim.plant

    def observe(self, sim, plant, t: float) -> list:
        """The observation at the sim time t (a list of floats: one conversion per step, not one per entry)."""
        v, alpha, omega, theta, x0, _ = sim.state().tolist()
        depth = self.x_s - x0
        climb = v * math.cos(theta - alpha)  # d x0 / dt: theta from the vertical, v_y = -v sin(alpha)
        if depth <= 0.0:
            to_surface = 0.0
        elif climb * TIME_TO_SURFACE_MAX > depth:
            to_surface = depth / climb
        else:
            to_surface = TIME_TO_SURFACE_MAX
        # immersion(x0, theta).sigma is wetted_fraction(x) without converting the state vector (~10x cheaper)
        return [theta - self.command.value(t), omega, v, alpha, depth, plant.immersion(x0, theta).sigma, to_surface]

    def action(self, action) -> float:
        a = np.asarray(action, dtype=np.float64)
        if a.size != 1:
            raise ValueError(f"action must hold one elevator command [rad] (got shape {a.shape})")
        u = float(a.reshape(-1)[0])
        if not math.isfinite(u):
            raise ValueError(f"action (elevator command) must be finite (got {u!r})")
        return min(max(u, -self.delta_max), self.delta_max)

    def advance(self, sim, u: float) -> tuple:
        """One control period with the elevator u; returns (time reached, status, sim ended, message)."""
        duration = self.control_period
        if self.t_end - sim.time() <= duration * (1.0 + 1e-9):
            # the last period: past t_end, so the run ends there (the simulator stops at t_end; a
            # duration of exactly t_end - time() can fall short of it by a rounding)
            duration *= 1.5
        step = sim.step(duration, u)
        return step.t, step.status, step.done, step.message

    def outcome(self, error, omega, u, t, status, ended) -> tuple:
        """(reward, terminated, truncated, why) of a step that reached t."""
        reward = -((error / self.error_scale) ** 2 + self.effort_weight * (u / self.delta_max) ** 2)
        tumbled = not (abs(error) <= self.max_theta_error and abs(omega) <= self.max_omega)
        if tumbled or (ended and status != _core.IntegrationStatus.success):
            remaining = max(0.0, (self.t_end - t) / self.control_period)
            why = "tumble" if tumbled else status.name
            return reward - self.worst_step_cost * remaining, True, False, why
        if ended:  # at t_end
            return reward, False, True, "t_end"
        return reward, False, False, ""


class WaterExitPitchEnv(gym.Env):
    """The pitch channel of a scenario's vehicle through the water exit, one elevator command per
    control period (docs/gym.md).

    Observation (float32 Box, SI units, radians): theta - theta_c, omega, v, alpha, depth of the
    centre of buoyancy below the surface, wetted fraction sigma, time to surface
    (:data:`OBSERVATION_NAMES`). Action: the elevator command [rad], a Box [-delta_max, delta_max]
    of the scenario's plant; a command beyond it is clipped (the actuator saturates there anyway).
    The command replaces the scenario's law over the period; the law's own states keep running.

    Reward per step: -((theta - theta_c) / error_scale)^2 - effort_weight (u / delta_max)^2.
    Terminated on a tumble (|theta - theta_c| > the scenario's verdict max_theta_error or
    |omega| > max_omega) or when the simulator ends the run early (divergence, stall, a terminal
    event): the step's reward then also carries the cost of every step it skips at the tumble
    bounds, so a tumble never pays. Truncated at the scenario's t_end.

    ``reset(seed=s)`` draws the plant's parameters from the scenario's [uncertainty] table
    (``randomize=True``) with hsuv's sampling: episode k after ``reset(seed=s)`` flies run k of
    the random stream s, the plant run k of ``hsuv.montecarlo(scenario, seed=s)`` flies. ``info``
    holds ``t`` (sim time [s]), ``parameters`` (the sampled values) and, when a run ends, ``why``.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario="paper-fig3-physical", control_period: float = 0.05, error_scale: float = math.radians(1.0),
                 effort_weight: float = 0.01, randomize: bool = True, uncertainty=None, log: bool = False,
                 render_mode=None):
        if render_mode is not None:
            raise ValueError(f"render_mode: WaterExitPitchEnv renders nothing (got {render_mode!r}); "
                             "plot sim.result() instead")
        self._run = _Run(scenario, control_period, error_scale, effort_weight, randomize, uncertainty, log)
        self.observation_space = _observation_space()
        d = np.float32(self._run.delta_max)
        self.action_space = spaces.Box(-d, d, shape=(1,), dtype=np.float32)
        self._sim = None
        self._plant = None
        self._stream = None
        self._episode = 0
        self._parameters = {}
        self._ended = True

    @property
    def sim(self):
        """The run in progress (an ``hsuv._core.Simulator``): ``sim.result()`` is its log and metrics."""
        return self._sim

    @property
    def control_period(self) -> float:
        return self._run.control_period

    @property
    def max_episode_steps(self) -> int:
        return self._run.max_episode_steps

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None or self._stream is None:
            self._stream = int(seed) if seed is not None else int(self.np_random.integers(_SEED_MAX))
            self._episode = 0
        else:
            self._episode += 1
        self._parameters = self._run.sample(self._stream, self._episode)
        self._sim, self._plant = self._run.start(self._parameters)
        self._ended = False
        t = self._sim.time()
        obs = np.array(self._run.observe(self._sim, self._plant, t), dtype=np.float32)
        return obs, {"t": t, "parameters": dict(self._parameters)}

    def step(self, action):
        if self._ended:
            raise RuntimeError("step() after the episode ended: call reset()")
        u = self._run.action(action)
        t, status, ended, message = self._run.advance(self._sim, u)
        obs = self._run.observe(self._sim, self._plant, t)
        reward, terminated, truncated, why = self._run.outcome(obs[0], obs[1], u, t, status, ended)
        info = {"t": t, "parameters": dict(self._parameters)}
        if terminated or truncated:
            self._ended = True
            info["why"] = message or why
        return np.array(obs, dtype=np.float32), reward, terminated, truncated, info


class WaterExitPitchVectorEnv(gym.vector.VectorEnv):
    """N runs of :class:`WaterExitPitchEnv` held and stepped together (numpy in, numpy out), with
    the same observations, rewards, endings and sampling: sub-environment i after
    ``reset(seed=s)`` flies what ``WaterExitPitchEnv().reset(seed=s + i)`` flies, as in
    ``SyncVectorEnv``. Autoreset is gymnasium's next-step mode: the step after a sub-environment
    ended resets it (its reward 0, not terminated, not truncated) and returns its first observation."""

    metadata = {"render_modes": [], "autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP} \
        if hasattr(gym.vector, "AutoresetMode") else {"render_modes": []}

    def __init__(self, num_envs: int, scenario="paper-fig3-physical", control_period: float = 0.05,
                 error_scale: float = math.radians(1.0), effort_weight: float = 0.01, randomize: bool = True,
                 uncertainty=None, log: bool = False):
        if not hasattr(gym.vector, "AutoresetMode"):
            raise ImportError("WaterExitPitchVectorEnv needs gymnasium >= 1.0 (its vector API); "
                              "make_sync_vector_env works with older versions")
        self.num_envs = integer(num_envs, "num_envs", lo=1)
        self._run = _Run(scenario, control_period, error_scale, effort_weight, randomize, uncertainty, log)
        self.single_observation_space = _observation_space()
        d = np.float32(self._run.delta_max)
        self.single_action_space = spaces.Box(-d, d, shape=(1,), dtype=np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        n = self.num_envs
        self._sims = [None] * n
        self._plants = [None] * n
        self._streams = [None] * n
        self._episodes = [0] * n
        self._parameters = [{}] * n
        self._ended = [False] * n

    def _start(self, i: int) -> list:
        """Starts sub-environment i's episode; its first observation."""
        self._parameters[i] = self._run.sample(self._streams[i], self._episodes[i])
        self._sims[i], self._plants[i] = self._run.start(self._parameters[i])
        self._ended[i] = False
        return self._run.observe(self._sims[i], self._plants[i], self._sims[i].time())

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        n = self.num_envs
        if isinstance(seed, (list, tuple, np.ndarray)):
            seeds = [None if s is None else int(s) for s in seed]
            if len(seeds) != n:
                raise ValueError(f"reset(seed=[...]) needs {n} seeds, one per sub-environment (got {len(seeds)})")
        elif seed is not None:
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = [None] * n
        rows = []
        for i in range(n):
            if seeds[i] is not None or self._streams[i] is None:
                self._streams[i] = seeds[i] if seeds[i] is not None else int(self.np_random.integers(_SEED_MAX))
                self._episodes[i] = 0
            else:
                self._episodes[i] += 1
            rows.append(self._start(i))
        return np.array(rows, dtype=np.float32), {"t": np.array([sim.time() for sim in self._sims])}

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float64)
        if actions.size != self.num_envs:
            raise ValueError(f"actions must hold one elevator command [rad] per sub-environment, {self.num_envs} "
                             f"(got shape {actions.shape})")
        actions = actions.reshape(-1)
        if not np.all(np.isfinite(actions)):
            raise ValueError(f"actions (elevator commands) must be finite (got {actions[~np.isfinite(actions)][:3]!r})")
        u_all = np.clip(actions, -self._run.delta_max, self._run.delta_max)
        n = self.num_envs
        rows, rewards, terminated, truncated, times = [], [0.0] * n, [False] * n, [False] * n, [0.0] * n
        run, sims, plants, ended = self._run, self._sims, self._plants, self._ended
        for i, u in enumerate(u_all.tolist()):
            if ended[i]:  # next-step autoreset: this step starts the sub-environment's next episode
                self._episodes[i] += 1
                rows.append(self._start(i))
                continue
            sim = sims[i]
            t, status, done, _ = run.advance(sim, u)
            obs = run.observe(sim, plants[i], t)
            rewards[i], terminated[i], truncated[i], _ = run.outcome(obs[0], obs[1], u, t, status, done)
            times[i] = t
            ended[i] = terminated[i] or truncated[i]
            rows.append(obs)
        return (np.array(rows, dtype=np.float32), np.array(rewards), np.array(terminated), np.array(truncated),
                {"t": np.array(times)})

    def parameters(self, i: int) -> dict:
        """The sampled parameters of sub-environment i's episode."""
        return dict(self._parameters[i])


def make_sync_vector_env(num_envs: int, **kwargs):
    """``num_envs`` :class:`WaterExitPitchEnv` (same keyword arguments) in a ``gymnasium.vector.SyncVectorEnv``."""
    n = integer(num_envs, "num_envs", lo=1)
    return gym.vector.SyncVectorEnv([lambda: WaterExitPitchEnv(**kwargs) for _ in range(n)])


def _make_vector(num_envs: int = 1, **kwargs):
    return WaterExitPitchVectorEnv(num_envs, **kwargs)


def register_envs():
    """Registers ``hsuv/WaterExitPitch-v0`` with gymnasium (done on import; also gymnasium's
    ``gymnasium.envs`` entry point of hsuv)."""
    if ENV_ID in gym.envs.registry:
        return
    extra = {}
    try:  # gymnasium >= 1.0: gymnasium.make_vec(ENV_ID, n, vectorization_mode="vector_entry_point")
        import inspect

        if "vector_entry_point" in inspect.signature(gym.register).parameters:
            extra["vector_entry_point"] = "hsuv.envs:_make_vector"
    except (TypeError, ValueError):  # pragma: no cover
        pass
    gym.register(id=ENV_ID, entry_point="hsuv.envs:WaterExitPitchEnv", **extra)


register_envs()
