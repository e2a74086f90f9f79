"""The native batched vector env of WMRTrack-v0 (``gym.make_vec``'s vector_entry_point)."""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from wmr_gym.envs.wmr_track import WMRTrackEnv, check_action

__all__ = ["WMRTrackVectorEnv"]


#: How stable-baselines3 takes this vector env (SB3 knows its own ``VecEnv``s, not Gymnasium's vector envs).
SB3_HINT = (
    "a Gymnasium vector env; for stable-baselines3 wrap it in "
    "tuners.algorithms.one_step_env.SB3VecEnvAdapter (with tuners.algorithms.rewards.ShapedReward(env, 'log'))"
)


class _NamesTheAdapter(type):
    """The class's repr says how SB3 takes it: SB3 refuses an env it does not know by printing ``type(env)``,
    so its message then names the adapter (``wmr_gym`` itself imports nothing of SB3 or ``tuners``)."""

    def __repr__(cls) -> str:
        return f"<class '{cls.__module__}.{cls.__qualname__}' ({SB3_HINT})>"


class WMRTrackVectorEnv(VectorEnv, metaclass=_NamesTheAdapter):
    """N copies of :class:`WMRTrackEnv` simulated in one batched pass per step.

    Stable-baselines3 takes it through ``tuners.algorithms.one_step_env.SB3VecEnvAdapter`` (SB3 does not
    take Gymnasium's vector envs; handed one, its error message names the adapter).

    Every step is a whole episode for every sub-env, so the vector env resets them
    in the same step (``AutoresetMode.SAME_STEP``): the returned observation is
    the next episode's (constant for a fixed task). Sub-env i is seeded with
    ``seed + i`` like Gymnasium's own vector envs, and its results equal those of
    a single :class:`WMRTrackEnv` seeded the same way.

    ``infos`` holds, per key, an array over the sub-envs (and Gymnasium's ``_key``
    masks): ``cost``, ``mse`` (N, 3), ``gains`` (N, k), ``diverged``,
    ``diverge_time``, ``peak_torque``, ``peak_force``, ``peak_speed``,
    ``peak_turn_rate``, ``clipped`` (N, k) bool; with ``constraints``, also
    ``fitness``, ``feasible`` and ``violations`` (``{metric: (N,)}``).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs) -> None:
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError("WMRTrackVectorEnv does not render; use a single WMRTrackEnv")
        kwargs.pop("max_episode_steps", None)
        self._template = WMRTrackEnv(**kwargs)
        self.problem = self._template.problem
        self.num_envs = int(num_envs)
        self.single_action_space = self._template.action_space
        self.single_observation_space = self._template.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.episodes = self._template.episodes
        self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._contexts = [None] * self.num_envs
        self._obs = np.tile(self.episodes.observation(None), (self.num_envs, 1))
        self.render_mode = None

    def _draw_contexts(self) -> None:
        if self.episodes.contextual:
            self._contexts = [self.episodes.draw_context(rng) for rng in self._rngs]
            self._obs = np.stack([self.episodes.observation(c) for c in self._contexts])

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, (int, np.integer)) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
            self._rngs = [seeding.np_random(int(s))[0] for s in seeds]
        self._draw_contexts()
        return self._obs.copy(), {}

    def step(self, actions):
        a, clipped = check_action(actions, self.action_space.shape, self._template.param_names)
        gains = self.problem.space.from_action(a)
        episode_seeds = [int(rng.integers(2**63 - 1)) if self.episodes.seeded else 0 for rng in self._rngs]
        result = self.episodes.run(gains, self._contexts, episode_seeds)
        judged = self._template.assess(result)
        rewards = -np.asarray(judged.fitness, dtype=np.float64)
        n = self.num_envs
        infos = {
            "cost": result.cost.copy(),
            "mse": result.mse.copy(),
            "gains": gains,
            "diverged": result.diverged.copy(),
            "diverge_time": result.diverge_time.copy(),
            "peak_torque": result.peak_torque.copy(),
            "peak_force": result.peak_force.copy(),
            "peak_speed": result.peak_speed.copy(),
            "peak_turn_rate": result.peak_turn_rate.copy(),
            "clipped": clipped,
        }
        if self._template.constraints is not None:
            infos["fitness"] = judged.fitness.copy()
            infos["feasible"] = judged.feasible.copy()
            infos["violations"] = {name: judged.violations[:, j].copy() for j, name in enumerate(judged.names)}
        for key in list(infos):
            infos["_" + key] = np.ones(n, dtype=bool)
        terminated = np.ones(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        if self.episodes.contextual:
            infos["context"] = np.array(self._contexts, dtype=object)
            infos["_context"] = np.ones(n, dtype=bool)
            self._draw_contexts()  # same-step autoreset: the next episodes' contexts
        return self._obs.copy(), rewards, terminated, truncated, infos

    def close_extras(self, **kwargs) -> None:
        self._template.close()
