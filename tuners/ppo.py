"""PPO (stable-baselines3) as a tuner: the objective becomes a one-step environment."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from tuners._rng import preserved_global_rngs
from tuners.base import BudgetedObjective, Tuner, check_float_option, check_int_option
from tuners.one_step_env import REWARD_SHAPES, ObjectiveVectorEnv, SB3VecEnvAdapter, to_box

__all__ = ["PPOTuner"]


class PPOTuner(Tuner):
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

    Hyperparameters for one-step episodes (defaults): ``n_envs`` 16 episodes per
    vector step and ``n_steps`` 4, so one rollout is 64 episodes (a generation);
    ``n_epochs`` 10 over minibatches of ``batch_size`` 32; ``learning_rate`` 1e-3;
    ``gamma`` is irrelevant (every step is terminal: the advantage is the reward
    minus the value, a learned baseline); ``ent_coef`` 0; ``clip_range`` 0.2;
    ``log_std_init`` -0.7 (initial std 0.5 of the half-width of the box, wide
    enough to explore, narrow enough to learn from 64 samples); a small
    [32, 32] MLP for the (constant-observation) policy and value;
    ``reward_shape`` "rank" (centred ranks within each batch: scale-free, robust
    to diverged runs). Rollouts are whole: a budget that leaves less than a whole
    rollout after the last one stays unused (``evaluations`` tells).

    Passed through to stable-baselines3: ``policy_kwargs`` (a dict merged over the
    two above, e.g. ``{"activation_fn": torch.nn.ReLU}``), ``tensorboard_log`` (a
    folder: SB3 logs the training there) and ``callbacks`` (a list of SB3
    callbacks, run after the budget's own stop callback). These are not recorded in
    a leaderboard cell's key beyond their repr.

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
    defaults: ClassVar[dict[str, Any]] = {
        "n_envs": 16,
        "n_steps": 4,
        "batch_size": 32,
        "n_epochs": 10,
        "learning_rate": 1e-3,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "log_std_init": -0.7,
        "net_arch": (32, 32),
        "reward_shape": "rank",
        "policy_kwargs": None,
        "tensorboard_log": None,
        "callbacks": None,
    }

    def _check_options(self, options: dict[str, Any]) -> None:
        for key in ("n_envs", "n_steps", "batch_size", "n_epochs"):
            check_int_option(options, key, 1)
        check_float_option(options, "learning_rate", 1e-8, 1.0)
        check_float_option(options, "clip_range", 1e-4, 10.0)
        check_float_option(options, "ent_coef", 0.0, 10.0)
        check_float_option(options, "log_std_init", -10.0, 2.0)
        arch = options["net_arch"]
        if not (isinstance(arch, (tuple, list)) and all(isinstance(h, int) and h > 0 for h in arch)):
            raise ValueError(f"option 'net_arch' must be a sequence of positive ints, got {arch!r}")
        if options["reward_shape"] not in REWARD_SHAPES:
            raise ValueError(f"option 'reward_shape' must be one of {list(REWARD_SHAPES)}")
        if options["policy_kwargs"] is not None and not isinstance(options["policy_kwargs"], dict):
            raise ValueError(f"option 'policy_kwargs' must be a dict, got {options['policy_kwargs']!r}")
        if options["tensorboard_log"] is not None:
            if not isinstance(options["tensorboard_log"], str):
                raise ValueError(f"option 'tensorboard_log' must be a folder name, got {options['tensorboard_log']!r}")
            import importlib.util

            if importlib.util.find_spec("tensorboard") is None:
                raise ValueError("option 'tensorboard_log' needs the tensorboard package: pip install tensorboard")
        callbacks = options["callbacks"]
        if callbacks is not None and not isinstance(callbacks, (list, tuple)):
            raise ValueError("option 'callbacks' must be a list of stable-baselines3 callbacks")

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

    def _vector_env(self, f: BudgetedObjective, n_envs: int):
        """WMRTrack-v0's native vector env for a wmr_gym objective, else an ObjectiveVectorEnv."""
        from wmr_gym.envs.vector import WMRTrackVectorEnv
        from wmr_gym.objective import Objective

        objective = f.target
        plain = isinstance(objective, Objective) and type(objective).__call__ is Objective.__call__
        plain = plain and type(objective).evaluate is Objective.evaluate  # a subclass's own cost is respected
        plain = plain and objective.constraints is None  # the native env's reward would be the unconstrained cost
        if plain and np.array_equal(objective.bounds, f.bounds):
            return WMRTrackVectorEnv(n_envs, problem=objective.problem), "gains"
        return ObjectiveVectorEnv(f.objective, f.bounds, n_envs), "x"  # through the run's asks

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        o = self.options
        if f.x0 is not None:  # the warm start is evaluated first; the policy is not seeded with it
            f(f.x0[: max(1, f.remaining - 1)])
        train_budget = f.remaining - 1
        n_envs = max(2, min(o["n_envs"], train_budget))  # SB3 needs >= 2 samples per rollout
        n_steps = max(1, min(o["n_steps"], train_budget // n_envs))
        rollout = n_envs * n_steps
        rollouts = train_budget // rollout  # 0 for a budget too small to train on
        batch = min(o["batch_size"], rollout)
        while rollout % batch:  # a minibatch size that divides the rollout
            batch -= 1
        batch = max(batch, 2) if rollout >= 2 else rollout
        with preserved_global_rngs():
            import torch
            from stable_baselines3 import PPO
            from stable_baselines3.common.callbacks import BaseCallback

            threads = torch.get_num_threads()
            torch.set_num_threads(1)
            try:
                env, key = self._vector_env(f, n_envs)  # the adapter counts its episodes
                venv = SB3VecEnvAdapter(env, f.budget, reward_shape=o["reward_shape"], point_key=key)
                model = PPO(
                    "MlpPolicy",
                    venv,
                    n_steps=n_steps,
                    batch_size=batch,
                    n_epochs=o["n_epochs"],
                    learning_rate=o["learning_rate"],
                    gamma=0.0,
                    gae_lambda=1.0,
                    clip_range=o["clip_range"],
                    ent_coef=o["ent_coef"],
                    policy_kwargs={
                        "net_arch": list(o["net_arch"]),
                        "log_std_init": o["log_std_init"],
                        **(o["policy_kwargs"] or {}),
                    },
                    seed=int(self.rng.integers(2**31 - 1)),
                    device="cpu",
                    verbose=0,
                    tensorboard_log=o["tensorboard_log"],
                )

                class StopWhenExhausted(BaseCallback):
                    def _on_step(self) -> bool:
                        return not venv.exhausted

                if rollouts > 0:
                    callback = [StopWhenExhausted(), *(o["callbacks"] or [])]
                    model.learn(total_timesteps=rollouts * rollout, callback=callback)
                obs = np.zeros((1, *venv.observation_space.shape), dtype=np.float32)
                if key == "gains":
                    obs = venv.env.reset()[0][:1]
                mean_action, _ = model.predict(obs, deterministic=True)
            finally:
                torch.set_num_threads(threads)
        x_mean = to_box(mean_action[0], bounds)
        extra: dict[str, Any] = {"rollouts": rollouts, "episodes_per_rollout": rollout, "policy_mean_x": x_mean}
        if f.remaining > 0:
            extra["policy_mean_cost"] = float(f(x_mean[None, :])[0])
        return extra
