"""WMRTrack-v0: episodic tuning of a controller's gains (the paper's hybrid by default)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wmr_gym.constraints import Assessment, assess_result, make_constraints
from wmr_gym.envs.episodes import EpisodeSource
from wmr_gym.problem import ProblemOptions, TuningProblem, check_problem_options, make_problem
from wmr_gym.simulator import SimResult
from wmr_gym.tasks.contexts import CONTEXT_FEATURES
from wmr_gym.tasks.trajectories import FEATURE_NAMES

if TYPE_CHECKING:  # **options: Unpack[ProblemOptions] types the keywords
    from typing_extensions import Unpack

__all__ = ["WMRTrackEnv", "check_action", "constraint_info", "step_info"]

OBS_HIGH = 1.0e4  # bound of the task features (s, m, m/s, rad/s)


def check_action(action, shape: tuple[int, ...], names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Validate actions; return (clipped float64 actions, mask of clipped entries).

    Raises ValueError for a wrong shape or non-finite entries, naming them
    (``names`` are the parameters of the last axis).
    """
    a = np.asarray(action, dtype=float)
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape} ({', '.join(names)}), got {a.shape}")
    if not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))
        where = []
        for idx in bad[:10]:
            idx = tuple(int(i) for i in idx)
            where.append(f"{list(idx)} ({names[idx[-1]]}) = {a[idx]}")
        raise ValueError(f"action has non-finite entries: {', '.join(where)}")
    clipped = np.minimum(np.maximum(a, -1.0), 1.0)  # np.clip's bits for finite entries, without its wrappers
    return clipped, clipped != a


def step_info(
    result: SimResult, i: int, gains: np.ndarray, clipped: np.ndarray, names: tuple[str, ...]
) -> dict[str, Any]:
    """The info dict of run i of a batch (``names``: the controller's parameters)."""
    info = _step_info(result, i, gains, clipped, names)
    if result.controller_stats is not None:  # the NMPC's solves: ms_mean, ms_p95, ms_max, iterations, failures
        info["solver"] = dict(result.controller_stats[i])
    return info


def _step_info(result: SimResult, i: int, gains: np.ndarray, clipped: np.ndarray, names) -> dict[str, Any]:
    return {
        "cost": float(result.cost[i]),
        "mse": result.mse[i].copy(),
        "gains": gains[i].copy(),
        "diverged": bool(result.diverged[i]),
        "diverge_time": float(result.diverge_time[i]),
        "peak_torque": float(result.peak_torque[i]),
        "peak_force": float(result.peak_force[i]),
        "peak_speed": float(result.peak_speed[i]),
        "peak_turn_rate": float(result.peak_turn_rate[i]),
        "clipped": [names[j] for j in np.flatnonzero(clipped[i])],
    }


def constraint_info(judged: Assessment, i: int) -> dict[str, Any]:
    """The constraint entries of run i's info dict."""
    return {
        "fitness": float(judged.fitness[i]),
        "feasible": bool(judged.feasible[i]),
        "violations": judged.violation_dict(i),
    }


class WMRTrackEnv(gym.Env):
    """Tune the gains of a tracking controller (the paper's LQR-FOPID by default), one closed loop per episode.

    ## Description

    A differential-drive wheeled mobile robot (Hussein, FME Transactions 51 (2023)
    140-148) tracks a reference trajectory under a hybrid controller: two
    fractional-order PID loops on the kinematic errors command the body speeds,
    and an LQR loop with feed-forward turns them into wheel forces and torques.
    One action is a whole gain vector; the episode is one whole closed-loop
    simulation of the task with those gains, so every episode has exactly one
    step (``terminated=True``). It is controller tuning posed as an episodic
    (one-step, contextual-bandit) RL task.

    ## Action Space

    ``Box(-1, 1, (k,), float32)``, mapped affinely onto the physical bounds of the
    controller's k parameters (SB3's convention), log-affinely for a parameter on a
    log scale (``log_scale``). For the default ``lqr_fopid``,
    k = 11: kp, ki, kd, lambda, mu, q1..q4, r_force, r_torque (see
    :mod:`wmr_gym.gains`); ``controller="kanayama_lqr"`` has 9, and so on
    (``wmr_gym.available_controllers()``, ``env.unwrapped.problem.controller``).
    The physical vector is ``info["gains"]``. Finite actions outside [-1, 1] are
    clipped and named in ``info["clipped"]``; non-finite actions raise ``ValueError``.

    ## Observation Space

    ``Box(0, 1e4, (6,), float32)``: a fixed description of the task, namely
    duration (s), path length (m), mean and max reference speed (m/s), mean and
    max |reference turn rate| (rad/s). Constant for a fixed task.

    With ``contexts`` (contextual tuning) it is ``Box(0, 1e4, (7,), float32)``:
    the episode's context, drawn at reset from the ``split`` of a
    :class:`wmr_gym.tasks.contexts.ContextDistribution`: trajectory family (one-hot
    S-shape, circle, figure-8), speed (m/s), size factor, payload (mass factor),
    duration (min). ``info["context"]`` holds the :class:`Context`.

    ## Rewards

    ``-cost``. The cost is the weighted
    sum of MSE(e_x), MSE(e_y), MSE(e_theta) over the control samples (plus an
    optional effort term); a run that diverges gets a finite cost worse than any
    run that did not. ``info`` holds ``cost`` (raw), ``mse`` (3,), ``gains`` (k,),
    ``diverged``, ``diverge_time``, ``peak_torque`` (N m), ``peak_force`` (N),
    ``peak_speed`` (m/s), ``peak_turn_rate`` (rad/s), ``clipped``.

    With ``constraints`` (e.g. ``{"peak_torque": 10.0}``) the reward is made from
    the run's fitness instead of its cost (Deb's feasibility rules by default, or
    a penalty: :mod:`wmr_gym.constraints`), and ``info`` adds ``fitness``,
    ``feasible`` and ``violations`` (``{metric: relative violation}``, 0 where
    the limit holds).

    The reward is not reshaped here: an agent that wants ``-log10(cost)`` or
    within-batch ranks wraps the env, as Gymnasium does it
    (``gymnasium.wrappers.TransformReward``, or the RL tuners' one vocabulary,
    ``tuners.algorithms.rewards.ShapedReward``, on the vector env).

    ## Starting State

    The robot starts at rest at the task's start pose (plus ``initial_offset``).

    ## Episode End

    After the one step: ``terminated=True``, ``truncated=False``.

    ## Arguments

    ```python
    gym.make("WMRTrack-v0", task="s_shape", controller="lqr_fopid", robot=None, plant=None,
             controller_config=None, sim=None, bounds=None, initial_offset=None,
             task_kwargs=None, render_mode=None, problem=None,
             scenarios=None, contexts=None, split="train", backend=None, constraints=None,
             log_scale=None, gradient=False)
    ```

    * ``task``: a registered task name (``wmr_gym.available_tasks()``) or a Task.
    * ``controller``: a registered controller (``wmr_gym.available_controllers()``)
      or a :class:`wmr_gym.ControllerSpec`; the action has its parameter count.
    * ``robot``, ``plant``, ``controller_config``, ``sim``: :class:`RobotParams`,
      :class:`PlantOptions`, :class:`ControllerConfig`, :class:`SimConfig` or dicts
      of their fields.
    * ``bounds``: (k, 2) physical parameter bounds (default: the controller's).
    * ``log_scale``: parameter names searched on a log scale (default: the
      controller's; :mod:`wmr_gym.search_space`): the action maps log-affinely
      onto their bounds, which must be > 0.
    * ``backend``: ``"compiled"`` (the default: one numba kernel) or ``"numpy"``
      (the readable reference); ``WMRTRACK_BACKEND`` sets the default.
    * ``initial_offset``: [dX, dY, dtheta] added to the start pose.
    * ``constraints``: ``{metric: limit}`` (``wmr_gym.constraints.CONSTRAINT_METRICS``)
      or a :class:`wmr_gym.constraints.Constraints` (see Rewards).
    * ``render_mode``: ``"rgb_array"`` for a picture of the last episode's path.
    * ``problem``: a prebuilt :class:`wmr_gym.TuningProblem` instead of the
      options above (what ``make_objective(...).problem`` holds).
    * ``scenarios``: a preset name (``"robust"``), a
      :class:`wmr_gym.tasks.scenarios.ScenarioDistribution` or a dict: each episode
      draws its plant variation, initial offset and sensor noise from its seed.
    * ``contexts``: ``True``, a :class:`wmr_gym.tasks.contexts.ContextDistribution` or a
      dict of its fields: contextual tuning (see Observation Space); ``split``
      ``"train"`` (default) or ``"test"`` (the held-out contexts).

    * ``gradient``: ``True`` adds ``info["gradient"]`` (d cost / d parameters, physical,
      exact: :mod:`wmr_gym.gradients`) and ``info["action_gradient"]`` (d cost / d action;
      0 where the action was clipped); plain episodes only (no scenarios, contexts or
      constraints), and a differentiable controller (``spec.differentiable``).

    ``gym.make_vec("WMRTrack-v0", num_envs=N)`` returns :class:`WMRTrackVectorEnv`,
    which simulates N gain vectors in one batched pass.

    ## Examples

    One episode is one closed loop of the gains the action maps to:

    >>> import gymnasium as gym
    >>> import wmr_gym
    >>> env = gym.make("WMRTrack-v0", task="circle", backend="numpy")
    >>> obs, info = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    >>> terminated, reward <= 0.0
    (True, True)
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        task="s_shape",
        *,
        render_mode: str | None = None,
        problem: TuningProblem | None = None,
        scenarios=None,
        contexts=None,
        split: str = "train",
        constraints=None,
        gradient: bool = False,
        **options: Unpack[ProblemOptions],
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: {self.metadata['render_modes']}")
        check_problem_options(options, "WMRTrack-v0")
        if problem is not None:
            if not isinstance(problem, TuningProblem):
                raise ValueError(f"problem must be a TuningProblem, got {type(problem).__name__}")
            given = [k for k, v in options.items() if v is not None]
            if given:
                raise ValueError(f"pass either problem= or the problem options, not both (got {given})")
            self.problem = problem
        else:
            self.problem = make_problem(task, **options)
        self.constraints = make_constraints(constraints)
        self.render_mode = render_mode
        self.episodes = EpisodeSource(self.problem, scenarios, contexts, split)
        self.gradient = self._check_gradient(gradient, scenarios, contexts)
        self.param_names = self.problem.controller.param_names
        self.action_space = spaces.Box(-1.0, 1.0, (self.problem.dim,), dtype=np.float32)
        n_obs = len(CONTEXT_FEATURES) if self.episodes.contextual else len(FEATURE_NAMES)
        self.observation_space = spaces.Box(0.0, OBS_HIGH, (n_obs,), dtype=np.float32)
        self.context = None
        self._obs = self.episodes.observation(None)
        self._traces = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.context = self.episodes.draw_context(self.np_random)
        self._obs = self.episodes.observation(self.context)
        info = {"context": self.context} if self.context is not None else {}
        return self._obs.copy(), info

    def step(self, action):
        a, clipped = check_action(action, self.action_space.shape, self.param_names)
        gains = self.problem.space.from_action(a)[None, :]
        episode_seed = int(self.np_random.integers(2**63 - 1)) if self.episodes.seeded else 0
        if self.gradient:
            return self._step_with_gradient(gains, clipped, episode_seed)
        result = self.episodes.run(gains, [self.context], [episode_seed], record=self.render_mode is not None)
        self._traces = result.traces
        info = step_info(result, 0, gains, clipped[None, :], self.param_names)
        if self.constraints is None:  # the fitness is the cost
            reward = -info["cost"]
        else:
            judged = self.assess(result)
            reward = -float(judged.fitness[0])
            info.update(constraint_info(judged, 0))
        if self.context is not None:
            info["context"] = self.context
        return self._obs.copy(), reward, True, False, info

    def _check_gradient(self, gradient: bool, scenarios, contexts) -> bool:
        if gradient and (scenarios is not None or contexts is not None or self.constraints is not None):
            raise ValueError("gradient=True needs plain episodes: no scenarios, contexts or constraints")
        if gradient:
            from wmr_gym.controllers.registry import check_differentiable

            check_differentiable(self.problem.controller)
        return bool(gradient)

    def _step_with_gradient(self, gains: np.ndarray, clipped: np.ndarray, episode_seed: int):
        """One episode with ``info["gradient"]`` (d cost / d gains) and ``info["action_gradient"]`` (d cost / d a)."""
        from wmr_gym.gradients.rollout import value_and_grad

        seeds = [episode_seed] if self.problem.plant.noisy else None
        out = value_and_grad(self.problem, gains, seeds=seeds)
        result = out.result
        self._traces = None
        info = step_info(result, 0, gains, clipped[None, :], self.param_names)
        info["gradient"] = out.grad[0].copy()
        dx_da = 0.5 * self.problem.space.unit_jacobian(gains[0])
        info["action_gradient"] = np.where(clipped, 0.0, out.grad[0] * dx_da)  # a clipped action does not move x
        return self._obs.copy(), -float(result.cost[0]), True, False, info

    def assess(self, result: SimResult) -> Assessment:
        """A batch of runs judged against the env's constraints (none: fitness is the cost)."""
        return assess_result(result, self.constraints, self.problem.sim.worst_tracking_cost)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode='rgb_array'")
            return None
        from wmr_gym.rendering import render_path

        if self._traces is None:
            return np.zeros((480, 480, 3), dtype=np.uint8)
        name = self.context.family if self.context is not None else self.problem.task.name
        return render_path(self._traces, 0, title=f"WMRTrack-v0: {name}")
