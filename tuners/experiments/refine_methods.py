"""How ``wmrtrack refine`` proposes the next gains to try on the robot, from the trials so far.

Every method sees the same :class:`Context`: the box of the controller's parameters, the simulation's gains
(tuned in simulation), the simulation's cost of any gains (the gains file's robot, a batch at a time), the
simulation's safety verdict of any gains, and the trials so far (:class:`Trial`: gains, the robot's measured
cost, whether the robot reported it unsafe, and its recorded poses). A method is a pure function of them and
its seed: the k-th proposal is recomputed from the first k trials, so a proposal survives the process that
made it, and an interrupted ``ask`` leaves nothing to undo. The parameters are searched in the box scaled to
[0, 1]; the costs on a log scale (a tracking cost spans decades).

* ``sim``: the simulation's gains, unrefined (every proposal is them);
* ``cma``: CMA-ES from the simulation's gains (sigma 0.1 of the box, population 4), no simulation in the loop;
* ``bo_scratch``: Bayesian optimisation on the robot alone: a GP (BoTorch's ``SingleTaskGP``) on the log cost,
  4 Sobol points, then expected improvement over the whole box; no simulation, no safety;
* ``sim_residual``: the simulation as the GP's prior mean. A GP fits the residual log(robot) - log(sim) of the
  trials; a candidate's predicted log cost is log sim + the residual's mean minus its standard deviation (a
  lower confidence bound). Candidates are Sobol points in a trust region around the best trial (TuRBO's rule:
  the side doubles after a new best, halves after a failure or an unsafe trial); the first that passes the
  simulation's verdict is proposed;
* ``reident``: closing the loop on the model. It re-identifies the robot's mass, friction and wheel inertia
  factors and a one-period delay from the recorded poses of the latest 5 trials (of 64 Sobol factor vectors and
  both delays, the one whose simulated poses, under each trial's gains, lie closest to the recorded ones),
  re-tunes the gains on the identified model by CMA-ES (64 simulations from the best trial) and proposes
  them if they pass the verdict and do not diverge on that model, else the best trial's gains. With no
  recorded run to identify from (costs told by hand), it proposes as ``sim_residual`` does.

Safety: ``sim_residual`` and ``reident`` propose only gains the simulation's verdict passes (no divergence,
the motor limits, the saturation bound, on the file's robot and perturbed robots); ``cma`` and ``bo_scratch``
are the baselines without it. The unsafe trials are counted by the caller.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["METHODS", "Context", "Trial", "propose", "trust_radius"]

#: ``reident``: the recorded trials it identifies from (the latest), and the simulations of its re-tuning.
IDENTIFY_FROM, RETUNE_EVALS = 5, 64
#: The proposal methods, by name.
METHODS = ("sim", "cma", "bo_scratch", "sim_residual", "reident")


@dataclass(frozen=True)
class Trial:
    """One trial on the robot: the gains (k,), the measured cost, unsafe or not, and its recorded poses (T, 3)."""

    x: np.ndarray
    cost: float
    unsafe: bool = False
    poses: np.ndarray | None = None


@dataclass(frozen=True)
class Context:
    """What a method may use (module docstring).

    ``sim_cost(X)``: the simulation's costs (n,) of gains X (n, k); ``safe(X)``: the verdict's pass (n,) bool;
    ``simulate(X, factors, delay)``: the simulated poses (n, T, 3) of gains X on a robot of (mass, friction,
    wheel inertia) ``factors`` and ``delay`` periods, for ``reident``; ``retune(x0, factors, delay, evals)``:
    gains tuned from ``x0`` on that robot, and its verdict's ``safe``.
    """

    bounds: np.ndarray  # (k, 2)
    x_sim: np.ndarray
    sim_cost: Callable[[np.ndarray], np.ndarray]
    safe: Callable[[np.ndarray], np.ndarray]
    simulate: Callable | None = None
    retune: Callable | None = None
    candidates: int = 512
    extra: dict = field(default_factory=dict)

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        return (np.asarray(x, dtype=float) - lo) / (hi - lo)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        return lo + np.clip(u, 0.0, 1.0) * (hi - lo)


def _log(c) -> np.ndarray:
    return np.log(np.maximum(np.asarray(c, dtype=float), 1e-300))


def _sobol(n: int, d: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc

    return qmc.Sobol(d, scramble=True, seed=seed).random(n)


def _gp(u: np.ndarray, y: np.ndarray):
    """A fitted BoTorch SingleTaskGP on (u, y) and a function of its posterior (mean, sd) in y's units."""
    import torch
    from botorch.fit import fit_gpytorch_mll
    from botorch.models import SingleTaskGP
    from botorch.models.transforms import Normalize, Standardize
    from gpytorch.mlls import ExactMarginalLogLikelihood

    tx = torch.as_tensor(u, dtype=torch.float64)
    ty = torch.as_tensor(y, dtype=torch.float64).reshape(-1, 1)
    model = SingleTaskGP(tx, ty, input_transform=Normalize(u.shape[1], bounds=_unit(u.shape[1])),
                         outcome_transform=Standardize(1))  # fmt: skip
    try:
        fit_gpytorch_mll(ExactMarginalLogLikelihood(model.likelihood, model))
    except Exception:  # noqa: BLE001 - a fit that fails keeps the prior's hyperparameters
        pass

    def posterior(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        with torch.no_grad():
            p = model.posterior(torch.as_tensor(c, dtype=torch.float64))
            return p.mean.numpy().ravel(), np.sqrt(np.maximum(p.variance.numpy().ravel(), 0.0))

    return posterior


def _unit(d: int):
    import torch

    return torch.stack([torch.zeros(d, dtype=torch.float64), torch.ones(d, dtype=torch.float64)])


def trust_radius(trials: Sequence[Trial], start: float = 0.05, low: float = 0.005, high: float = 0.5) -> float:
    """The trust region's half side after ``trials`` (module docstring), replayed from the first."""
    radius, best = start, np.inf
    for t in trials:
        if t.unsafe or not np.isfinite(t.cost) or t.cost >= best:
            radius = max(low, radius / 2.0)
        else:
            radius = min(high, radius * 2.0) if np.isfinite(best) else radius
            best = t.cost
    return radius


def _incumbent(trials: Sequence[Trial]) -> Trial:
    ok = [t for t in trials if not t.unsafe and np.isfinite(t.cost)]
    return min(ok or trials, key=lambda t: t.cost if np.isfinite(t.cost) else np.inf)


def _first_safe(ctx: Context, ranked: np.ndarray, tried: np.ndarray, tries: int = 8) -> np.ndarray | None:
    """The first of ``ranked`` (physical gains, best first) not tried yet that the verdict passes."""
    fresh = [x for x in ranked if not any(np.allclose(x, t) for t in tried)][:tries]
    if not fresh:
        return None
    ok = ctx.safe(np.asarray(fresh))
    return next((x for x, good in zip(fresh, ok, strict=True) if good), None)


def _sim_residual(ctx: Context, trials: Sequence[Trial], seed: int) -> np.ndarray:
    if not trials:
        return ctx.x_sim
    best = _incumbent(trials)
    d = len(ctx.x_sim)
    radius = trust_radius(trials)
    u_best = ctx.to_unit(best.x)
    c = np.clip(u_best + (2.0 * _sobol(ctx.candidates, d, seed) - 1.0) * radius, 0.0, 1.0)
    xs = ctx.from_unit(c)
    prior = _log(ctx.sim_cost(xs))
    told = [t for t in trials if np.isfinite(t.cost)]
    resid = _log([t.cost for t in told]) - _log(ctx.sim_cost(np.array([t.x for t in told])))
    if len(told) >= 3:
        mean, sd = _gp(ctx.to_unit(np.array([t.x for t in told])), resid)(c)
    else:
        mean, sd = np.full(len(c), resid.mean() if len(resid) else 0.0), np.zeros(len(c))
    ranked = xs[np.argsort(prior + mean - sd)]
    x = _first_safe(ctx, ranked, np.array([t.x for t in trials]))
    return best.x if x is None else x


def _bo_scratch(ctx: Context, trials: Sequence[Trial], seed: int) -> np.ndarray:
    d = len(ctx.x_sim)
    start = _sobol(4, d, seed)
    if len(trials) < 4:
        return ctx.from_unit(start[len(trials)])
    from scipy.stats import norm

    u = ctx.to_unit(np.array([t.x for t in trials]))
    y = np.array([_log(t.cost) if np.isfinite(t.cost) else np.nan for t in trials])
    y = np.where(np.isfinite(y), y, np.nanmax(y) + 1.0 if np.isfinite(y).any() else 0.0)
    c = _sobol(2 * ctx.candidates, d, seed + len(trials))
    mean, sd = _gp(u, y)(c)
    z = (y.min() - mean) / np.maximum(sd, 1e-12)
    ei = (y.min() - mean) * norm.cdf(z) + sd * norm.pdf(z)
    return ctx.from_unit(c[int(np.argmax(ei))])


def _cma(ctx: Context, trials: Sequence[Trial], seed: int) -> np.ndarray:
    import cma

    es = cma.CMAEvolutionStrategy(ctx.to_unit(ctx.x_sim), 0.1,
                                  {"seed": seed + 1, "popsize": 4, "bounds": [0, 1], "verbose": -9})  # fmt: skip
    asked, costs = es.ask(), []
    for t in trials:  # replay: the same asks, told the costs measured of them
        costs.append(float(_log(t.cost)) if np.isfinite(t.cost) else 1e3)
        if len(costs) == len(asked):
            es.tell(asked, costs)
            asked, costs = es.ask(), []
    return ctx.from_unit(np.asarray(asked[len(costs)]))


def _reident(ctx: Context, trials: Sequence[Trial], seed: int) -> np.ndarray:
    recorded = [t for t in trials if t.poses is not None and np.isfinite(t.cost)][-IDENTIFY_FROM:]
    if not trials:
        return ctx.x_sim
    if not recorded or ctx.simulate is None or ctx.retune is None:  # costs told with no run: nothing to identify
        return _sim_residual(ctx, trials, seed)
    lo, hi = np.array([0.7, 0.5, 0.5]), np.array([1.3, 4.0, 3.0])  # mass, friction, wheel inertia factors
    grid = lo + _sobol(64, 3, seed) * (hi - lo)
    grid[:, 2] = np.round(grid[:, 2] * 2) / 2  # the wheels' inertia on 0.5 steps: a simulated batch a value
    xs = np.array([t.x for t in recorded])
    best, fit = None, np.inf
    for delay in (0, 1):
        sim = ctx.simulate(xs, grid, delay)  # (m, n, T, 3)
        for f, runs in zip(grid, sim, strict=True):
            err = np.mean([np.mean((s[: len(t.poses), :2] - t.poses[: len(s), :2]) ** 2)
                           for s, t in zip(runs, recorded, strict=True)])  # fmt: skip
            if err < fit:
                best, fit = (f, delay), err
    factors, delay = best
    x0 = _incumbent(trials).x
    x, safe = ctx.retune(x0, factors, delay, RETUNE_EVALS, seed)
    return x if safe and not any(np.allclose(x, t.x) for t in trials) else x0


_PROPOSERS: dict[str, Callable[[Context, Sequence[Trial], int], np.ndarray]] = {
    "sim": lambda ctx, trials, seed: ctx.x_sim,
    "cma": _cma,
    "bo_scratch": _bo_scratch,
    "sim_residual": _sim_residual,
    "reident": _reident,
}


def propose(method: str, ctx: Context, trials: Sequence[Trial], seed: int) -> np.ndarray:
    """The next gains (k,) of ``method`` after ``trials`` (module docstring); ValueError for an unknown method."""
    if method not in _PROPOSERS:
        raise ValueError(f"unknown refinement method {method!r}; choose one of {', '.join(METHODS)}")
    return np.asarray(_PROPOSERS[method](ctx, list(trials), int(seed) * 1000 + len(trials)), dtype=float)
