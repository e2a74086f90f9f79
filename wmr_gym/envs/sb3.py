"""WMRTrack-v0's native vector env as a stable-baselines3 ``VecEnv`` (needs the ``rl`` extra).

SB3's ``make_vec_env`` wraps N single envs in a ``DummyVecEnv`` and steps them one
at a time; :class:`WMRTrackSB3VecEnv` hands SB3 the native
:class:`~wmr_gym.envs.vector.WMRTrackVectorEnv`, which simulates the N episodes of a
step in one batched call. Every step is N whole episodes (``dones`` all True, the
observation of the next episodes returned at once and as ``terminal_observation``).

>>> from stable_baselines3 import PPO
>>> from wmr_gym.envs.sb3 import WMRTrackSB3VecEnv
>>> env = WMRTrackSB3VecEnv(16, reward_mode="log_cost")
>>> model = PPO("MlpPolicy", env, n_steps=4, batch_size=64, gamma=0.0)

``reward_mode="log_cost"`` (``-log10(cost)``) is the one for off-the-shelf SB3
training: the raw cost spans decades and diverged runs cost ~10^1 against ~10^-4.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv

__all__ = ["WMRTrackSB3VecEnv"]


class WMRTrackSB3VecEnv(VecEnv):
    """N sub-envs of ``WMRTrack-v0`` for SB3, simulated in one batch per step.

    Keyword arguments are those of ``gym.make("WMRTrack-v0", ...)``.
    """

    def __init__(self, num_envs: int = 16, **kwargs) -> None:
        self.env = gym.make_vec("WMRTrack-v0", num_envs=num_envs, **kwargs)
        self._actions: np.ndarray | None = None
        super().__init__(num_envs, self.env.single_observation_space, self.env.single_action_space)

    def reset(self):
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        obs, _ = self.env.reset(seed=seed)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.env.step(self._actions)
        dones = np.asarray(terminated) | np.asarray(truncated)
        keys = [k for k in infos if not k.startswith("_")]
        info_list = [{"terminal_observation": obs[i], **{k: infos[k][i] for k in keys}} for i in range(self.num_envs)]
        return obs, np.asarray(rewards, dtype=np.float32), dones, info_list

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.env, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.env, method_name)(*args, **kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)
