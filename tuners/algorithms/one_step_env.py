"""One-step environments for RL tuners, and an SB3 VecEnv adapter over them.

* :class:`ObjectiveVectorEnv` turns any batched objective into a Gymnasium vector
  env of one-step episodes: the action in [-1, 1]^d maps affinely onto the
  bounds, the reward is -cost, the observation a constant. For the robot the PPO
  tuner uses ``WMRTrack-v0``'s own native vector env instead (same mapping).
* :class:`SB3VecEnvAdapter`, the one stable-baselines3 ``VecEnv`` of the project,
  presents such a Gymnasium vector env (one-step episodes, same-step autoreset) to
  SB3; given an :class:`~tuners.contract.base.EvaluationBudget`, it counts every
  episode against it and refuses a batch that would not fit (the training callback
  then stops). The reward reaches SB3 as the env gives it: shape it first with
  :class:`~tuners.algorithms.rewards.ShapedReward`.

>>> import gymnasium as gym
>>> import wmr_gym  # registers WMRTrack-v0
>>> from stable_baselines3 import PPO
>>> from tuners.algorithms.one_step_env import SB3VecEnvAdapter
>>> from tuners.algorithms.rewards import ShapedReward
>>> venv = SB3VecEnvAdapter(ShapedReward(gym.make_vec("WMRTrack-v0", num_envs=16), "log"))
>>> model = PPO("MlpPolicy", venv, n_steps=4, batch_size=64, gamma=0.0)
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from stable_baselines3.common.vec_env import VecEnv

from tuners.contract.base import EvaluationBudget

__all__ = ["ObjectiveVectorEnv", "SB3VecEnvAdapter", "to_box"]


def to_box(action: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """[-1, 1]^d -> the box (clipped first): SB3's convention, and the mapping of WMRTrack-v0's actions."""
    a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    lo, hi = bounds[:, 0], bounds[:, 1]
    return lo + 0.5 * (a + 1.0) * (hi - lo)


class ObjectiveVectorEnv(VectorEnv):
    """A batched objective as N one-step episodes per step (``infos["cost"]``, ``infos["x"]``)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, objective, bounds: np.ndarray, num_envs: int) -> None:
        self.objective = objective
        self.bounds = np.asarray(bounds, dtype=float)
        self.num_envs = int(num_envs)
        d = self.bounds.shape[0]
        self.single_action_space = spaces.Box(-1.0, 1.0, (d,), dtype=np.float32)
        self.single_observation_space = spaces.Box(0.0, 1.0, (1,), dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._obs = np.zeros((self.num_envs, 1), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        return self._obs.copy(), {}

    def step(self, actions):
        x = to_box(actions, self.bounds)
        cost = np.asarray(self.objective(x), dtype=float)
        ones = np.ones(self.num_envs, dtype=bool)
        infos = {"cost": cost, "x": x, "_cost": ones, "_x": ones}
        return self._obs.copy(), -cost, ones.copy(), ~ones, infos


class SB3VecEnvAdapter(VecEnv):
    """stable-baselines3 ``VecEnv`` over a one-step Gymnasium vector env, optionally under a budget.

    Parameters
    ----------
    env : gymnasium.vector.VectorEnv
        One-step episodes, ``infos["cost"]`` per sub-env, and the physical point
        in ``infos[point_key]`` (``"gains"`` for ``WMRTrack-v0``, ``"x"`` for an
        :class:`ObjectiveVectorEnv`); its reward, shaped or not, goes to SB3.
    budget : EvaluationBudget, optional
        Every sub-env step is one evaluation, recorded with its cost. A step whose
        batch does not fit in the remaining budget is not taken: ``exhausted``
        turns True and zeros are returned (the tuners' callback stops training
        before that rollout is used). None: no budget, nothing recorded.
    """

    def __init__(self, env: VectorEnv, budget: EvaluationBudget | None = None, *, point_key: str = "gains"):
        self.env = env
        self.budget = budget
        self.point_key = point_key
        self.exhausted = False
        self._actions: np.ndarray | None = None
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

    def reset(self):
        obs, _ = self.env.reset(seed=self._seeds[0] if self._seeds and self._seeds[0] is not None else None)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        n = self.num_envs
        if self.budget is not None and (self.exhausted or self.budget.remaining < n):
            self.exhausted = True
            obs, _ = self.env.reset()
            return obs, np.zeros(n, dtype=np.float32), np.ones(n, dtype=bool), [{} for _ in range(n)]
        if self.budget is not None:
            self.budget.take(n)
        obs, rewards, terminated, truncated, infos = self.env.step(self._actions)
        cost = np.asarray(infos["cost"], dtype=float)
        if self.budget is not None:
            self.budget.record(np.asarray(infos[self.point_key]), np.where(np.isfinite(cost), cost, np.inf))
        dones = np.asarray(terminated) | np.asarray(truncated)
        info_list = [{"terminal_observation": obs[i], "cost": float(cost[i])} for i in range(n)]
        return obs, np.asarray(rewards, dtype=np.float32), dones, info_list

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.env, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        fn = getattr(self.env, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]
