"""What the stable-baselines3 tuners share: one-step episodes, the budget, the RNGs, the final policy mean.

A subclass (:class:`~tuners.algorithms.ppo.PPOTuner`, :class:`~tuners.algorithms.offpolicy.SACTuner`,
:class:`~tuners.algorithms.offpolicy.TD3Tuner`) says how many episodes a vector step holds
(:meth:`SB3Tuner._plan`) and builds its SB3 model (:meth:`SB3Tuner._model`); the
base runs it on the objective as one-step episodes (docs/design.md#the-rl-study):

* the warm start ``x0`` is evaluated first (it counts in the budget and can be the
  best point); the policy is not seeded with it;
* one evaluation is kept for the final policy's deterministic action (its mean),
  evaluated at the end (``extra["policy_mean_x"]``, ``extra["policy_mean_cost"]``);
* the episodes run on the objective's native vector env when it offers one (a plain ``wmr_gym``
  objective, else on an :class:`~tuners.algorithms.one_step_env.ObjectiveVectorEnv` that calls
  the objective (so a subclass's own cost, or a constrained objective's fitness, is
  what the agent sees; and every vector step is one ask of the run);
* SB3 seeds Python's, numpy's and torch's global RNGs: they are restored
  afterwards, and torch runs on one CPU thread (restored too).
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from tuners.algorithms.one_step_env import ObjectiveVectorEnv, SB3VecEnvAdapter, to_box
from tuners.algorithms.rewards import REWARD_SHAPES, ShapedReward
from tuners.contract.base import BudgetedObjective, Tuner
from tuners.contract.rng import preserved_global_rngs

__all__ = ["SB3Tuner", "SB3Options", "Plan", "check_net_arch"]


@dataclass(frozen=True)
class SB3Options:
    """What every stable-baselines3 tuner takes beside its own hyperparameters.

    ``reward_shape`` is one of :data:`~tuners.algorithms.rewards.REWARD_SHAPES`. The other three are passed through
    to SB3 and recorded in a leaderboard cell's key only by their repr: ``policy_kwargs`` (a dict merged over the
    tuner's own, e.g. ``{"activation_fn": torch.nn.ReLU}``), ``tensorboard_log`` (a folder: SB3 logs the training
    there; needs tensorboard) and ``callbacks`` (SB3 callbacks, run after the budget's own stop callback).
    """

    reward_shape: str = "rank"
    policy_kwargs: dict[str, Any] | None = None
    tensorboard_log: str | None = None
    callbacks: list | tuple | None = None


@dataclass(frozen=True)
class Plan:
    """How a run spends its training budget: ``n_envs`` episodes per vector step, ``timesteps`` in all."""

    n_envs: int
    timesteps: int
    extra: dict[str, Any] = field(default_factory=dict)  # reported in the result's extra
    settings: dict[str, Any] = field(default_factory=dict)  # the model's planned settings (not reported)


def check_net_arch(options: dict[str, Any]) -> None:
    arch = options["net_arch"]
    if not (isinstance(arch, (tuple, list)) and all(isinstance(h, int) and h > 0 for h in arch)):
        raise ValueError(f"option 'net_arch' must be a sequence of positive ints, got {arch!r}")


class SB3Tuner(Tuner):
    """Base of the stable-baselines3 tuners (module docstring); its subclasses' options extend
    :class:`SB3Options`."""

    Options: ClassVar[type | None] = SB3Options

    def _check_options(self, options: dict[str, Any]) -> None:
        if options["reward_shape"] not in REWARD_SHAPES:
            raise ValueError(f"option 'reward_shape' must be one of {list(REWARD_SHAPES)}")
        if options["tensorboard_log"] is not None and importlib.util.find_spec("tensorboard") is None:
            raise ValueError("option 'tensorboard_log' needs the tensorboard package: pip install tensorboard")

    def get_options(self) -> dict[str, Any]:
        """The options, with callbacks and classes in ``policy_kwargs`` named (so that they can be stored)."""

        def named(v):
            if isinstance(v, type):
                return f"{v.__module__}.{v.__qualname__}"
            if isinstance(v, dict):
                return {k: named(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [named(x) for x in v]
            return v if isinstance(v, (str, int, float, bool, type(None))) else type(v).__name__

        out = super().get_options()
        out["callbacks"] = named(out["callbacks"])
        out["policy_kwargs"] = named(out["policy_kwargs"])
        return out

    # --- what a subclass says -----------------------------------------------------------------------------------

    def _plan(self, train_budget: int) -> Plan:
        """How ``train_budget`` episodes (>= 0) are spent."""
        raise NotImplementedError

    def _model(self, venv: SB3VecEnvAdapter, plan: Plan, seed: int):
        """The SB3 model on ``venv`` (``seed`` drawn from the tuner's generator)."""
        raise NotImplementedError

    # --- the run ----------------------------------------------------------------------------------------------

    def _vector_env(self, f: BudgetedObjective, n_envs: int):
        """The objective's own vector env if it offers one for these bounds, else an ObjectiveVectorEnv.

        The protocol: an objective may have ``native_vector_env(num_envs, bounds)``, which returns a
        Gymnasium-style vector env whose ``infos["gains"]`` are the points it simulated and whose reward is
        the objective's cost, or None when it cannot (a wmr_gym objective under constraints, say).
        """
        native = getattr(f.target, "native_vector_env", None)
        env = native(n_envs, f.bounds) if callable(native) else None
        if env is not None:
            return env, "gains"
        return ObjectiveVectorEnv(f.objective, f.bounds, n_envs), "x"  # through the run's asks

    def _policy_kwargs(self, own: dict[str, Any]) -> dict[str, Any]:
        return {**own, **(self.options["policy_kwargs"] or {})}

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        o = self.options
        if f.x0 is not None:
            f(f.x0[: max(1, f.remaining - 1)])
        plan = self._plan(f.remaining - 1)
        with preserved_global_rngs():
            import torch
            from stable_baselines3.common.callbacks import BaseCallback

            threads = torch.get_num_threads()
            torch.set_num_threads(1)
            try:
                env, key = self._vector_env(f, plan.n_envs)  # the adapter counts its episodes
                venv = SB3VecEnvAdapter(ShapedReward(env, o["reward_shape"]), f.budget, point_key=key)
                model = self._model(venv, plan, int(self.rng.integers(2**31 - 1)))

                class StopWhenExhausted(BaseCallback):
                    def _on_step(self) -> bool:
                        return not venv.exhausted

                if plan.timesteps > 0:
                    model.learn(total_timesteps=plan.timesteps, callback=[StopWhenExhausted(), *(o["callbacks"] or [])])
                obs = np.zeros((1, *venv.observation_space.shape), dtype=np.float32)
                if key == "gains":
                    obs = env.reset()[0][:1]
                mean_action, _ = model.predict(obs, deterministic=True)
            finally:
                torch.set_num_threads(threads)
        x_mean = to_box(mean_action[0], bounds)
        extra: dict[str, Any] = {**plan.extra, "policy_mean_x": x_mean}
        if f.remaining > 0:
            extra["policy_mean_cost"] = float(f(x_mean[None, :])[0])
        return extra
