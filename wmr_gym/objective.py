"""A plain batched objective for optimisers: (n, k) physical parameters -> (n,) costs.

k is the tuned controller's parameter count (11 for the default hybrid, see
``wmr_gym.available_controllers()``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from wmr_gym.constraints import Assessment, Constraints, assess_result, make_constraints
from wmr_gym.controllers.registry import check_differentiable
from wmr_gym.problem import ProblemOptions, TuningProblem, check_problem_options, make_problem
from wmr_gym.simulator import SimResult
from wmr_gym.tasks.scenarios import Scenario, ScenarioDistribution, make_scenarios

if TYPE_CHECKING:  # **options: Unpack[ProblemOptions] types the keywords (typing_extensions: Python 3.10 too)
    from typing_extensions import Unpack

__all__ = ["Objective", "NoisyObjective", "RobustObjective", "cvar", "make_objective", "make_robust_objective"]


class Objective:
    """Cost of parameter vectors on one :class:`TuningProblem` (the env's simulator and options).

    Calling it with an (n, k) array of physical parameters returns the (n,) costs
    (lower is better; finite for every row it accepts). Rows outside ``bounds`` but
    inside the controller's domain (``problem.controller.domain``, e.g. orders in
    [0, 1], R weights > 0) are simulated as given: the bounds are the search box,
    not a constraint of the simulator. Non-finite entries and entries outside the
    domain raise ValueError naming them. With a noisy plant every call uses the same
    noise for every row (common random numbers, from ``seed``), so candidates
    compare fairly.

    With ``constraints`` (:class:`wmr_gym.constraints.Constraints` or
    ``{metric: limit}``, e.g. ``{"peak_torque": 10.0}``) a call returns each run's
    *fitness* (Deb's feasibility rules by default, or a penalty;
    docs/design.md#constraints-and-pareto-fronts) and :meth:`assess` gives the tracking cost and the
    violations beside it.
    Without, fitness and cost are one.

    Attributes
    ----------
    bounds : ndarray (k, 2)
    problem : TuningProblem
    param_names : tuple of k str
    constraints : Constraints or None
    """

    def __init__(self, problem: TuningProblem, seed: int = 0, constraints=None) -> None:
        self.problem = problem
        self.bounds = problem.bounds.copy()
        self.seed = int(seed)
        self.constraints: Constraints | None = make_constraints(constraints)

    @property
    def dim(self) -> int:
        return self.bounds.shape[0]

    @property
    def param_names(self) -> tuple[str, ...]:
        return self.problem.controller.param_names

    @property
    def space(self):
        """The search box with each parameter's scale (:class:`wmr_gym.search_space.SearchSpace`)."""
        return self.problem.space

    def evaluate(self, gains: np.ndarray, *, record: bool = False) -> SimResult:
        """The full :class:`SimResult` (costs, MSE triples, peaks, optional traces)."""
        g = self.problem.controller.check_params(gains, name="parameters")
        seeds = [self.seed] * g.shape[0] if self.problem.plant.noisy else None
        return self.problem.evaluate(g, seeds=seeds, record=record)

    def assess(self, gains: np.ndarray, *, record: bool = False) -> Assessment:
        """Costs, constraint violations (none without constraints) and fitness of a batch."""
        result = self.evaluate(gains, record=record)
        return assess_result(result, self.constraints, self.problem.sim.worst_tracking_cost)

    def native_vector_env(self, num_envs: int, bounds):
        """``WMRTrack-v0``'s vector env of this problem, for a tuner that runs episodes (the RL tuners' protocol).

        Returned only when its reward is this objective's cost over ``bounds``: not for a subclass that
        redefines the cost, not under constraints (the env's reward would be the unconstrained cost), not
        for other bounds; None otherwise, and the tuner goes through its asks.
        """
        own = type(self).__call__ is Objective.__call__ and type(self).evaluate is Objective.evaluate
        if not own or self.constraints is not None or not np.array_equal(self.bounds, bounds):
            return None
        from wmr_gym.envs.vector import WMRTrackVectorEnv

        return WMRTrackVectorEnv(int(num_envs), problem=self.problem)

    def value_and_grad(self, gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What ``__call__`` returns (n,) and its exact gradient (n, k), in the same physical coordinates.

        The complex-step rollout of :mod:`wmr_gym.gradients.rollout` (docs/design.md#exact-gradients).
        Under constraints,
        the fitness and its gradient (:func:`~wmr_gym.gradients.rollout.fitness_gradient`). A run that
        diverges gets a zero gradient (``diverged`` of :meth:`grad_info`). Only for a controller with
        ``spec.differentiable``.
        """
        info = self.grad_info(gains)
        if self.constraints is None:
            return info.cost, info.grad
        from wmr_gym.gradients.rollout import fitness_gradient

        worst = self.problem.sim.worst_tracking_cost
        fitness = assess_result(info.result, self.constraints, worst).fitness
        return fitness, fitness_gradient(info, self.constraints, worst)

    @property
    def gradient_available(self) -> bool:
        """Whether :meth:`value_and_grad` gives this objective's exact gradient: a differentiable controller,
        and the cost of this class (a subclass that redefines it, or the noisy twin, has none)."""
        same = type(self).__call__ is Objective.__call__ and type(self).evaluate is Objective.evaluate
        return bool(same and self.problem.controller.differentiable)

    def grad_info(self, gains: np.ndarray):
        """The tracking cost's value and gradient with the divergence flags, the metrics' gradients and the
        plain rollouts' result (a :class:`wmr_gym.gradients.rollout.Gradient`)."""
        from wmr_gym.gradients.rollout import value_and_grad

        check_differentiable(self.problem.controller)
        if type(self).__call__ is not Objective.__call__ or type(self).evaluate is not Objective.evaluate:
            raise ValueError(f"value_and_grad: {type(self).__name__} redefines the cost, whose gradient is not known")
        g = self.problem.controller.check_params(gains, name="parameters")
        seeds = [self.seed] * g.shape[0] if self.problem.plant.noisy else None
        return value_and_grad(self.problem, g, seeds=seeds)

    def __call__(self, gains: np.ndarray) -> np.ndarray:
        if self.constraints is None:
            return self.evaluate(gains).cost
        return self.assess(gains).fitness

    def __repr__(self) -> str:
        p = self.problem
        limits = "" if self.constraints is None else f", constraints={dict(self.constraints.limits)}"
        return f"Objective(task={p.task.name!r}, controller={p.controller.name!r}, dt={p.sim.dt}{limits})"


class NoisyObjective(Objective):
    """The noisy twin: as on hardware, two evaluations of the same gains differ.

    Every call draws new sensor noise for each run (the plant's ``pose_noise_sd`` and
    ``velocity_noise_sd``) and a new disturbance torque, uniform in +-|``disturbance_torque``|,
    from a generator seeded by ``seed``: the sequence of calls is reproducible, each call is
    not a repeat. The plant must have a noise level or a disturbance (a twin with neither would
    be silently deterministic: ValueError). :meth:`deterministic_twin` is the same problem with
    neither, on which the leaderboard scores a noisy run's final gains
    (:func:`tuners.harness.cells.result_row`).
    """

    def __init__(self, problem: TuningProblem, seed: int = 0, constraints=None) -> None:
        plant = problem.plant
        if not (plant.noisy or plant.disturbance_torque != 0.0):
            raise ValueError(
                "noisy=True needs a noise level: give the plant pose_noise_sd, velocity_noise_sd or "
                "disturbance_torque > 0 (e.g. plant={'pose_noise_sd': 1e-3, 'velocity_noise_sd': 5e-3, "
                "'disturbance_torque': 0.2})"
            )
        super().__init__(problem, seed=seed, constraints=constraints)
        self._rng = np.random.default_rng(seed)

    def evaluate(self, gains: np.ndarray, *, record: bool = False) -> SimResult:
        g = self.problem.controller.check_params(gains, name="parameters")
        plant, n = self.problem.plant, g.shape[0]
        seeds = [int(s) for s in self._rng.integers(2**63 - 1, size=n)] if plant.noisy else None
        plants = None
        if plant.disturbance_torque != 0.0:
            torques = self._rng.uniform(-1.0, 1.0, n) * abs(plant.disturbance_torque)
            plants = [replace(plant, disturbance_torque=float(d)) for d in torques]
        return self.problem.run(self.problem.build(g), seeds=seeds, plant=plants, record=record)

    def state_dict(self) -> dict:
        """The noise generator's state, as JSON data: a resumed run draws the noise it would have drawn."""
        return {"bit_generator": self._rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        """Restore the noise generator from :meth:`state_dict`."""
        self._rng.bit_generator.state = state["bit_generator"]

    def native_vector_env(self, num_envs: int, bounds):
        return None  # the env's own noise is drawn per episode from its seed, not from this twin's generator

    def grad_info(self, gains: np.ndarray):
        raise ValueError("value_and_grad: the noisy twin has no exact gradient (each call is a new draw)")

    def deterministic_twin(self) -> Objective:
        """The same problem without sensor noise or disturbance, with the same constraints."""
        quiet = replace(self.problem.plant, pose_noise_sd=0.0, velocity_noise_sd=0.0, disturbance_torque=0.0)
        return Objective(replace(self.problem, plant=quiet), seed=self.seed, constraints=self.constraints)

    def __repr__(self) -> str:
        return "Noisy" + super().__repr__()


def make_objective(
    task="s_shape", *, seed: int = 0, constraints=None, noisy: bool = False, **options: Unpack[ProblemOptions]
) -> Objective:
    """The batched cost of gain vectors on one task: what every tuner minimises.

    Parameters
    ----------
    task : str or Task
        A registered task (``wmr_gym.available_tasks()``) or a :class:`~wmr_gym.tasks.trajectories.Task`.
    seed : int
        Fixes the noise of a noisy plant (and the first draw of the noisy twin).
    constraints : dict, optional
        ``{metric: limit}`` (``"peak_torque"``, ...): the cost of a run past a limit is penalised
        (:class:`Objective`).
    noisy : bool
        True gives the noisy twin (:class:`NoisyObjective`): the plant's noise and disturbance redrawn at every
        evaluation, as on hardware.
    **options
        :class:`~wmr_gym.problem.ProblemOptions`: ``controller``, ``robot``, ``plant``, ``controller_config``,
        ``sim``, ``bounds``, ``initial_offset``, ``task_kwargs``, ``backend``, ``log_scale``.

    Returns
    -------
    Objective
        ``objective(X (n, k)) -> costs (n,)``, with ``.bounds`` (k, 2) and ``.problem``.

    Raises
    ------
    ValueError
        For an unknown task, controller, plant or option field (the message lists the valid ones).

    Examples
    --------
    >>> import numpy as np
    >>> objective = make_objective("circle", controller="bsc_fopid", backend="numpy")
    >>> objective.bounds.shape
    (13, 2)
    >>> objective(np.asarray(objective.problem.controller.default)[None]).shape
    (1,)
    """
    cls = NoisyObjective if noisy else Objective
    check_problem_options(options, "make_objective")
    return cls(make_problem(task, **options), seed=seed, constraints=constraints)


RISKS = ("mean", "cvar")


def cvar(costs, alpha: float = 0.2) -> np.ndarray:
    """Conditional value at risk along the last axis: the mean of the worst ``ceil(alpha n)`` of n costs."""
    c = np.asarray(costs, dtype=float)
    worst = int(np.ceil(alpha * c.shape[-1]))
    return np.sort(c, axis=-1)[..., -worst:].mean(axis=-1)


class RobustObjective:
    """Cost of gain vectors over K sampled scenarios (mean or CVaR).

    The K scenarios (:class:`wmr_gym.tasks.scenarios.Scenario`: plant, initial offset,
    noise seed) are drawn once from ``seed``; every candidate of every call meets
    the same K (common random numbers), so tuners compare fairly. ``risk="mean"``
    averages the K costs; ``risk="cvar"`` averages the worst ``ceil(alpha K)``.
    One call simulates n x K closed loops in one batch.
    """

    def __init__(
        self,
        problem: TuningProblem,
        scenarios: ScenarioDistribution,
        k: int = 8,
        *,
        risk: str = "mean",
        alpha: float = 0.2,
        seed: int = 0,
    ) -> None:
        if not isinstance(k, int) or k < 1:
            raise ValueError(f"k (number of scenarios) must be an integer >= 1, got {k!r}")
        if risk not in RISKS:
            raise ValueError(f"unknown risk {risk!r}; valid: {list(RISKS)}")
        if not 0 < alpha <= 1:
            raise ValueError(f"alpha must be in (0, 1], got {alpha!r}")
        base = type(problem.plant)(model=problem.plant.model, model_params=problem.plant.model_params)
        if problem.plant != base:
            raise ValueError("give the plant variation as scenarios, not as plant options too (a plant model is fine)")
        self.problem = problem
        self.bounds = problem.bounds.copy()
        self.distribution = scenarios
        self.risk, self.alpha, self.k = risk, float(alpha), k
        rng = np.random.default_rng(seed)
        self.scenarios: list[Scenario] = [scenarios.sample(rng) for _ in range(k)]
        model = {"model": problem.plant.model, "model_params": problem.plant.model_params}
        #: each scenario's plant on the problem's plant model (the draws' factors, the problem's model)
        self.scenario_plants = [replace(sc.plant, **model) for sc in self.scenarios]

    @property
    def space(self):
        """The search box with each parameter's scale (:class:`wmr_gym.search_space.SearchSpace`)."""
        return self.problem.space

    def scenario_costs(self, gains: np.ndarray) -> np.ndarray:
        """Costs (n, K) of n gain vectors in each scenario."""
        g = self.problem.controller.check_params(gains, name="parameters")
        plants, offsets, seeds = self._scenario_runs(g.shape[0])
        ctrl = self.problem.build(np.repeat(g, self.k, axis=0))
        return self.problem.run(ctrl, seeds=seeds, plant=plants, initial_offset=offsets).cost.reshape(-1, self.k)

    def _scenario_runs(self, n: int) -> tuple[list, np.ndarray, list | None]:
        """Plants, initial offsets and noise seeds of n candidates x K scenarios (candidate-major)."""
        plants = list(self.scenario_plants) * n
        offsets = np.tile(np.array([sc.initial_offset for sc in self.scenarios]), (n, 1))
        seeds = [sc.noise_seed for sc in self.scenarios] * n if any(p.noisy for p in plants) else None
        return plants, offsets, seeds

    def value_and_grad(self, gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Robust costs (n,) and their gradients (n, k): the mean of the K scenarios' gradients, or for the CVaR
        the mean of the gradients of the worst ``ceil(alpha K)`` scenarios (a subgradient where two tie)."""
        from wmr_gym.gradients.rollout import value_and_grad

        check_differentiable(self.problem.controller)
        g = self.problem.controller.check_params(gains, name="parameters")
        n, k = g.shape[0], self.k
        plants, offsets, seeds = self._scenario_runs(n)
        out = value_and_grad(self.problem, np.repeat(g, k, axis=0), seeds=seeds, plants=plants, offsets=offsets)
        costs, grads = out.cost.reshape(n, k), out.grad.reshape(n, k, -1)
        if self.risk == "mean":
            return costs.mean(axis=1), grads.mean(axis=1)
        worst = int(np.ceil(self.alpha * k))
        idx = np.argsort(costs, axis=1, kind="stable")[:, -worst:]
        picked = np.take_along_axis(grads, idx[:, :, None], axis=1)
        return cvar(costs, self.alpha), picked.mean(axis=1)

    def __call__(self, gains: np.ndarray) -> np.ndarray:
        costs = self.scenario_costs(gains)
        if self.risk == "mean":
            return costs.mean(axis=1)
        return cvar(costs, self.alpha)


def make_robust_objective(
    task="s_shape", *, scenarios="robust", k: int = 8, risk: str = "mean", alpha: float = 0.2, seed: int = 0,
    **options: Unpack[ProblemOptions],
) -> RobustObjective:  # fmt: skip
    """The cost of gain vectors over ``k`` sampled robots: what robust tuning minimises.

    Parameters
    ----------
    task : str or Task
        As :func:`make_objective`'s.
    scenarios : str, ScenarioDistribution or dict
        The distribution the ``k`` scenarios are drawn from: a preset name (``"robust"``, ``"nominal"``; see
        :data:`~wmr_gym.tasks.scenarios.SCENARIO_PRESETS`), a distribution, or a dict of its fields.
    k : int
        The scenarios, drawn once from ``seed``: every candidate of every call meets the same ``k``.
    risk : {"mean", "cvar"}
        The mean of the ``k`` costs, or the mean of the worst ``ceil(alpha k)``.
    alpha : float
        The CVaR's share, in (0, 1].
    seed : int
        Draws the scenarios.
    **options
        :class:`~wmr_gym.problem.ProblemOptions`, as :func:`make_objective` takes them; the plant's variation
        goes in ``scenarios``, not in ``plant`` (a plant model is fine).

    Returns
    -------
    RobustObjective
        ``objective(X (n, d)) -> (n,)``, simulating n x k closed loops in one batch.

    Raises
    ------
    ValueError
        For a bad ``k``, ``risk`` or ``alpha``, an unknown preset, or a plant variation given as an option.
    TypeError
        For an unknown option (naming the closest valid one).
    """
    check_problem_options(options, "make_robust_objective")
    return RobustObjective(
        make_problem(task, **options), make_scenarios(scenarios), k, risk=risk, alpha=alpha, seed=seed
    )
