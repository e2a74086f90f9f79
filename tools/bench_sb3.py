"""stable-baselines3 PPO learning throughput on WMRTrack-v0, in episodes per second.

    python tools/bench_sb3.py [--task s_shape] [--timesteps 2048]

Two ways to hand the env to SB3, each with both backends: one plain
``gym.make("WMRTrack-v0")`` env in SB3's ``DummyVecEnv`` (n_steps 64), and the
native vector env of 16 sub-envs through the project's one SB3 adapter
(:class:`tuners.algorithms.one_step_env.SB3VecEnvAdapter`, n_steps 4). Both learn
on ``-log10(cost)``: a ``gymnasium.wrappers.TransformReward`` on the plain env, the
RL tuners' :class:`tuners.algorithms.rewards.ShapedReward` on the vector env.
(This lives in tools/ because it needs both ``wmr_gym`` and ``tuners``, and
``wmr_gym.bench`` may import nothing of ``tuners``.)
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import wmr_gym  # noqa: F401  (registers WMRTrack-v0)
from tuners.algorithms.one_step_env import SB3VecEnvAdapter
from tuners.algorithms.rewards import COST_FLOOR, ShapedReward
from wmr_gym.jit import BACKENDS


def _log_reward(reward: float) -> float:
    return float(-np.log10(max(-reward, COST_FLOOR)))


def episodes_per_second(task: str, timesteps: dict[str, int]) -> list[tuple[str, str, float]]:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    out = []
    for backend in BACKENDS:
        kw = {"task": task, "backend": backend}
        cases = (
            (
                "one gym.make env (DummyVecEnv)",
                make_vec_env(
                    "WMRTrack-v0",
                    n_envs=1,
                    env_kwargs=kw,
                    wrapper_class=gym.wrappers.TransformReward,
                    wrapper_kwargs={"func": _log_reward},
                ),
                64,
            ),
            (
                "native vector env, 16 sub-envs",
                SB3VecEnvAdapter(ShapedReward(gym.make_vec("WMRTrack-v0", 16, **kw), "log")),
                4,
            ),
        )
        for label, env, n_steps in cases:
            model = PPO("MlpPolicy", env, n_steps=n_steps, batch_size=64, gamma=0.0, seed=0, device="cpu")
            t0 = time.perf_counter()
            model.learn(total_timesteps=timesteps[backend])
            out.append((label, backend, model.num_timesteps / (time.perf_counter() - t0)))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="s_shape")
    parser.add_argument("--timesteps", type=int, default=2048, help="episodes learnt with the compiled backend")
    args = parser.parse_args(argv)
    if args.timesteps < 64:
        parser.error("--timesteps must be >= 64")
    rates = episodes_per_second(args.task, {"numpy": 128, "compiled": args.timesteps})
    print("SB3 PPO learning, episodes per second:")
    for label, backend, rate in rates:
        print(f"  {label:<32} {backend:<9} {rate:8.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
