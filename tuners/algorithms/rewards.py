"""The RL tuners' one reward vocabulary, and the vector-env wrapper that applies it.

An environment of one-step tuning episodes rewards an episode with ``-cost``
(``WMRTrack-v0`` and :class:`~tuners.algorithms.one_step_env.ObjectiveVectorEnv`
alike; under constraints the cost is the run's fitness). How an agent sees that
reward is the agent's concern, so it is shaped here, by a wrapper, as Gymnasium
reshapes rewards (``gymnasium.wrappers.vector.TransformReward``):

>>> import gymnasium as gym
>>> import wmr_gym  # registers WMRTrack-v0
>>> from tuners.algorithms.rewards import ShapedReward
>>> venv = ShapedReward(gym.make_vec("WMRTrack-v0", num_envs=16), "log")

The shapes (:data:`REWARD_SHAPES`), each of the batch's costs ``c = -reward``:

* ``"rank"``: the centred rank of ``c`` within the batch, in [-0.5, 0.5] (lower
  cost, higher reward), as natural evolution strategies do it: invariant to the
  cost's scale and to the huge costs of diverged runs. On-policy only: a rank
  means nothing outside its batch.
* ``"raw"``: the reward itself, ``-c``.
* ``"log"``: ``-log10(c)`` (``c`` floored at 1e-12): stationary across batches, which a
  replay buffer needs, and compressed over the decades the costs span (a diverged
  run costs ~10^1 against ~10^-4).

A non-finite cost ranks last; under "raw" and "log" a non-finite reward becomes
the batch's lowest finite reward minus one, so that no NaN reaches a network.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper
from scipy.stats import rankdata

__all__ = ["REWARD_SHAPES", "ShapedReward", "check_shape", "shape_rewards"]

REWARD_SHAPES = ("rank", "raw", "log")
COST_FLOOR = 1e-12


def check_shape(shape: str) -> str:
    """``shape`` if it is one of :data:`REWARD_SHAPES`, else ValueError naming them."""
    if shape not in REWARD_SHAPES:
        raise ValueError(f"unknown reward shape {shape!r}; valid: {list(REWARD_SHAPES)}")
    return shape


def shape_rewards(cost: np.ndarray, shape: str) -> np.ndarray:
    """The rewards (float64) of a batch of costs under ``shape`` (module docstring)."""
    cost = np.asarray(cost, dtype=float)
    safe = np.where(np.isfinite(cost), cost, np.inf)
    n = safe.size
    if check_shape(shape) == "rank":
        return 0.5 - (rankdata(safe) - 0.5) / n if n > 1 else np.zeros(n)
    rewards = -np.log10(np.maximum(safe, COST_FLOOR)) if shape == "log" else -cost
    ok = np.isfinite(rewards)
    floor = rewards[ok].min() - 1.0 if ok.any() else -1.0
    return np.where(ok, rewards, floor)


class ShapedReward(VectorWrapper):
    """A vector env of one-step episodes whose rewards are shaped by :func:`shape_rewards`.

    Parameters
    ----------
    env : gymnasium.vector.VectorEnv
        Rewards ``-cost`` (one step, one episode per sub-env).
    shape : "rank", "raw" or "log"
        See the module docstring.
    """

    def __init__(self, env: VectorEnv, shape: str = "rank") -> None:
        super().__init__(env)
        self.shape = check_shape(shape)

    def step(self, actions):
        obs, rewards, terminated, truncated, infos = self.env.step(actions)
        shaped = shape_rewards(-np.asarray(rewards, dtype=float), self.shape)
        return obs, shaped, terminated, truncated, infos
