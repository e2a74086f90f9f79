"""One-step environments for RL tuners, and an SB3 VecEnv adapter over them.

* :class:`ObjectiveVectorEnv` turns any batched objective into a Gymnasium vector
  env of one-step episodes: the action in [-1, 1]^d maps affinely onto the
  bounds, the reward is -cost, the observation a constant. For the robot the PPO
  tuner uses ``WMRTrack-v0``'s own native vector env instead (same mapping).
* :class:`SB3VecEnvAdapter` presents such a Gymnasium vector env (one-step
  episodes, same-step autoreset) to stable-baselines3 as a ``VecEnv``, counting
  every episode against the tuner's :class:`~tuners.contract.base.EvaluationBudget` and
  refusing a batch that would not fit (the training callback then stops).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from scipy.stats import rankdata
from stable_baselines3.common.vec_env import VecEnv

from tuners.contract.base import EvaluationBudget

__all__ = ["ObjectiveVectorEnv", "SB3VecEnvAdapter", "REWARD_SHAPES"]

REWARD_SHAPES = ("rank", "raw", "log")
_COST_FLOOR = 1e-12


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
    """stable-baselines3 ``VecEnv`` over a one-step Gymnasium vector env, under a budget.

    Parameters
    ----------
    env : gymnasium.vector.VectorEnv
        One-step episodes, ``infos["cost"]`` per sub-env, and the physical point
        in ``infos[point_key]``.
    budget : EvaluationBudget
        Every sub-env step is one evaluation. A step whose batch does not fit in
        the remaining budget is not taken: ``exhausted`` turns True and zeros are
        returned (the PPO tuner's callback stops training before that rollout is
        used).
    reward_shape : "rank", "raw" or "log"
        "rank": the reward of each episode is the centred rank of its cost within
        the batch, in [-0.5, 0.5] (lower cost, higher reward), as in natural
        evolution strategies: invariant to the cost's scale and to the huge costs
        of diverged runs (on-policy: every batch is fresh). "raw": the env's own
        reward. "log": ``-log10(cost)``, stationary across batches, which a replay
        buffer needs (the off-policy tuners' default), and compressed over the
        decades the costs span.
    """

    def __init__(self, env: VectorEnv, budget: EvaluationBudget, *, reward_shape: str = "rank", point_key="x"):
        if reward_shape not in REWARD_SHAPES:
            raise ValueError(f"unknown reward_shape {reward_shape!r}; valid: {list(REWARD_SHAPES)}")
        self.env = env
        self.budget = budget
        self.reward_shape = reward_shape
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
        if self.exhausted or self.budget.remaining < n:
            self.exhausted = True
            obs, _ = self.env.reset()
            return obs, np.zeros(n, dtype=np.float32), np.ones(n, dtype=bool), [{} for _ in range(n)]
        self.budget.take(n)
        obs, rewards, terminated, truncated, infos = self.env.step(self._actions)
        cost = np.asarray(infos["cost"], dtype=float)
        safe = np.where(np.isfinite(cost), cost, np.inf)
        self.budget.record(np.asarray(infos[self.point_key]), safe)
        if self.reward_shape == "rank":
            rewards = 0.5 - (rankdata(safe) - 0.5) / n if n > 1 else np.zeros(1)
        else:
            if self.reward_shape == "log":
                rewards = -np.log10(np.maximum(safe, _COST_FLOOR))
            rewards = np.asarray(rewards, dtype=float)
            ok = np.isfinite(rewards)
            floor = rewards[ok].min() - 1.0 if ok.any() else -1.0
            rewards = np.where(ok, rewards, floor)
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
