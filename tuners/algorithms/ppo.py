"""PPO (stable-baselines3) as a tuner: the objective becomes a one-step environment."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from tuners.algorithms.one_step_env import SB3VecEnvAdapter
from tuners.algorithms.sb3_base import Plan, SB3Options, SB3Tuner, check_net_arch
from tuners.contract.base import check_float_option, check_int_option

__all__ = ["PPOTuner", "PPOOptions"]


@dataclass(frozen=True)
class PPOOptions(SB3Options):
    """PPO's hyperparameters for one-step episodes, and :class:`SB3Options`.

    ``n_envs`` 16 episodes a vector step and ``n_steps`` 4 make one rollout of 64 episodes (a generation);
    ``n_epochs`` 10 over minibatches of ``batch_size`` 32. There is no ``gamma``: every step is terminal, so the
    advantage is the reward minus a learned baseline. ``log_std_init`` -0.7 starts the policy's std at 0.5 of the
    box's half-width, wide enough to explore and narrow enough to learn from 64 samples; ``net_arch`` is the
    (constant-observation) policy's and value's MLP. ``reward_shape`` "rank" (centred ranks within each batch) is
    scale-free and robust to diverged runs.
    """

    n_envs: int = 16
    n_steps: int = 4
    batch_size: int = 32
    n_epochs: int = 10
    learning_rate: float = 1e-3
    clip_range: float = 0.2
    ent_coef: float = 0.0
    log_std_init: float = -0.7
    net_arch: tuple[int, ...] = (32, 32)
    reward_shape: str = "rank"


class PPOTuner(SB3Tuner):
    """Proximal policy optimisation (SB3) on one-step episodes: a Gaussian policy over gains.

    Every episode is one evaluation: the policy samples a point (an action in
    [-1, 1]^d mapped onto the bounds), the objective scores it, the episode ends.
    For a plain ``wmr_gym`` objective the environment is ``WMRTrack-v0``'s native
    vector env over the same problem (through :class:`SB3VecEnvAdapter`); for any
    other objective, a subclass of ``Objective`` that redefines its cost included,
    an :class:`ObjectiveVectorEnv` that calls it (with a noisy plant the env draws
    each episode's own noise, as ``WMRTrack-v0`` does, rather than the
    objective's common noise). The budget counts episodes; one
    evaluation is kept for the final policy's mean action, evaluated at the end
    (``extra["policy_mean_x"]``, ``extra["policy_mean_cost"]``); ``best_x`` is the
    best point seen over all episodes.

    Its options are :class:`PPOOptions`.

    Warm start: the rows of ``x0`` are evaluated first (they count in the budget
    and can be the best point); the policy itself is not seeded with them.

    Ask/tell: without a known ``wmr_gym`` objective every rollout is one ask of
    ``n_envs`` points; with one (``minimize``) PPO trains on the native vector env
    and asks only for the final policy's mean, so a checkpoint then holds no
    training (use SB3's own ``model.save`` through a callback for that).

    SB3 seeds Python's, numpy's and torch's global RNGs; the tuner restores them
    afterwards, and runs torch on one CPU thread (restored too).
    """

    name = "ppo"
    Options = PPOOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        for key in ("n_envs", "n_steps", "batch_size", "n_epochs"):
            check_int_option(options, key, 1)
        check_float_option(options, "learning_rate", 1e-8, 1.0)
        check_float_option(options, "clip_range", 1e-4, 10.0)
        check_float_option(options, "ent_coef", 0.0, 10.0)
        check_float_option(options, "log_std_init", -10.0, 2.0)
        check_net_arch(options)

    def minimum_budget(self) -> int:
        """One whole rollout and the policy mean's evaluation."""
        return self.options["n_envs"] * self.options["n_steps"] + 1

    def _plan(self, train_budget: int) -> Plan:
        o = self.options
        n_envs = max(2, min(o["n_envs"], train_budget))  # SB3 needs >= 2 samples per rollout
        n_steps = max(1, min(o["n_steps"], train_budget // n_envs))
        rollout = n_envs * n_steps
        rollouts = train_budget // rollout  # 0 for a budget too small to train on
        batch = min(o["batch_size"], rollout)
        while rollout % batch:  # a minibatch size that divides the rollout
            batch -= 1
        batch = max(batch, 2) if rollout >= 2 else rollout
        extra = {"rollouts": rollouts, "episodes_per_rollout": rollout}
        return Plan(n_envs, rollouts * rollout, extra, {"n_steps": n_steps, "batch_size": batch})

    def _model(self, venv: SB3VecEnvAdapter, plan: Plan, seed: int):
        from stable_baselines3 import PPO

        o = self.options
        return PPO(
            "MlpPolicy",
            venv,
            n_steps=plan.settings["n_steps"],
            batch_size=plan.settings["batch_size"],
            n_epochs=o["n_epochs"],
            learning_rate=o["learning_rate"],
            gamma=0.0,
            gae_lambda=1.0,
            clip_range=o["clip_range"],
            ent_coef=o["ent_coef"],
            policy_kwargs=self._policy_kwargs({"net_arch": list(o["net_arch"]), "log_std_init": o["log_std_init"]}),
            seed=seed,
            device="cpu",
            verbose=0,
            tensorboard_log=o["tensorboard_log"],
        )
