"""SAC and TD3 (stable-baselines3) as tuners: off-policy actor-critics on one-step episodes.

Tuning gains episode by episode is a contextual bandit with a constant context:
one action, one reward, the episode ends. The settings follow from that
(docs/design.md#the-rl-study):

* ``gamma`` 0: no bootstrapping across episodes (every step is terminal anyway,
  so the critic learns the expected reward of an action, nothing more);
* ``learning_starts`` 256 episodes of uniform exploration before the first update
  (the replay buffer needs a spread of actions for the critic to rank them);
* ``train_freq`` 1 vector step of ``n_envs`` 8 episodes, then ``gradient_steps``
  4 updates on minibatches of ``batch_size`` 128 from a buffer that holds the
  whole run;
* ``reward_shape`` "log" (``-log10(cost)``): a replay buffer mixes batches, so
  the reward must mean the same in each (the on-policy "rank" does not), and the
  log compresses the decades between a diverged run and a good one;
* a [64, 64] MLP for actor and critic, ``learning_rate`` 1e-3; SAC tunes its
  entropy coefficient (``ent_coef`` "auto"); TD3 explores with Gaussian action
  noise of ``action_noise`` 0.3 (of the half-width of the box).

The shared behaviour (warm start, the policy mean's final evaluation, the native
env, the global RNGs) is :class:`~tuners.algorithms.sb3_base.SB3Tuner`'s. A budget below
:meth:`minimum_budget` still runs (learning starts earlier, so the conformance
suite's budgets of 1-7 work), but it is no longer the configured method; studies
report such cells instead of running them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from tuners.algorithms.one_step_env import SB3VecEnvAdapter
from tuners.algorithms.sb3_base import Plan, SB3Options, SB3Tuner, check_net_arch
from tuners.contract.base import check_float_option, check_int_option

__all__ = ["SACTuner", "TD3Tuner", "OffPolicyOptions", "SACOptions", "TD3Options"]


@dataclass(frozen=True)
class OffPolicyOptions(SB3Options):
    """What SAC and TD3 take: the replay schedule of the module docstring, and :class:`SB3Options`."""

    n_envs: int = 8
    learning_starts: int = 256
    train_freq: int = 1
    gradient_steps: int = 4
    batch_size: int = 128
    learning_rate: float = 1e-3
    net_arch: tuple[int, ...] = (64, 64)
    reward_shape: str = "log"


@dataclass(frozen=True)
class SACOptions(OffPolicyOptions):
    """SAC's options: :class:`OffPolicyOptions` and its entropy coefficient, "auto" (SB3 tunes it) or a number."""

    ent_coef: str | float = "auto"


@dataclass(frozen=True)
class TD3Options(OffPolicyOptions):
    """TD3's options: :class:`OffPolicyOptions` and the sd of its Gaussian action noise (of the box's half-width)."""

    action_noise: float = 0.3


class OffPolicyTuner(SB3Tuner):
    """What SAC and TD3 share: the replay schedule of the module docstring."""

    algorithm: ClassVar[str]
    Options = OffPolicyOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        for key in ("n_envs", "train_freq", "gradient_steps", "batch_size"):
            check_int_option(options, key, 1)
        check_int_option(options, "learning_starts", 0)
        check_float_option(options, "learning_rate", 1e-8, 1.0)
        check_net_arch(options)

    def minimum_budget(self) -> int:
        """Exploration, one vector step of learning, and the policy mean's evaluation."""
        return self.options["learning_starts"] + self.options["n_envs"] + 1

    def _plan(self, train_budget: int) -> Plan:
        o = self.options
        n_envs = max(1, min(o["n_envs"], train_budget))
        steps = train_budget // n_envs
        starts = min(o["learning_starts"], max(0, (steps - 1) * n_envs))  # a short run still learns once
        settings = {"learning_starts": starts, "buffer_size": max(1, steps * n_envs)}
        extra = {"episodes_per_step": n_envs, "learning_starts": starts}
        return Plan(n_envs, steps * n_envs, extra, settings)

    def _common(self, venv: SB3VecEnvAdapter, plan: Plan, seed: int) -> dict[str, Any]:
        o = self.options
        return {
            "policy": "MlpPolicy",
            "env": venv,
            "learning_rate": o["learning_rate"],
            "buffer_size": plan.settings["buffer_size"],
            "learning_starts": plan.settings["learning_starts"],
            "batch_size": o["batch_size"],
            "gamma": 0.0,
            "train_freq": (o["train_freq"], "step"),
            "gradient_steps": o["gradient_steps"],
            "policy_kwargs": self._policy_kwargs({"net_arch": list(o["net_arch"])}),
            "seed": seed,
            "device": "cpu",
            "verbose": 0,
            "tensorboard_log": o["tensorboard_log"],
        }


class SACTuner(OffPolicyTuner):
    """Soft actor-critic (SB3) on one-step episodes (module docstring for its settings)."""

    name = "sac"
    Options = SACOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        ent = options["ent_coef"]
        if not (ent == "auto" or (isinstance(ent, (int, float)) and ent > 0)):
            raise ValueError(f"option 'ent_coef' must be 'auto' or a number > 0, got {ent!r}")

    def _model(self, venv: SB3VecEnvAdapter, plan: Plan, seed: int):
        from stable_baselines3 import SAC

        return SAC(**self._common(venv, plan, seed), ent_coef=self.options["ent_coef"])


class TD3Tuner(OffPolicyTuner):
    """Twin delayed DDPG (SB3) on one-step episodes (module docstring for its settings)."""

    name = "td3"
    Options = TD3Options

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        check_float_option(options, "action_noise", 0.0, 2.0)

    def _model(self, venv: SB3VecEnvAdapter, plan: Plan, seed: int):
        import numpy as np
        from stable_baselines3 import TD3
        from stable_baselines3.common.noise import NormalActionNoise

        d = venv.action_space.shape[0]
        noise = NormalActionNoise(np.zeros(d), np.full(d, self.options["action_noise"]))
        return TD3(**self._common(venv, plan, seed), action_noise=noise)
