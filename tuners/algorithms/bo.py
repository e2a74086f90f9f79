"""Gaussian-process Bayesian optimisation with BoTorch (the ``bo`` extra): the tuner for tens of real trials.

The tuner of the hardware regime, where an evaluation is a run of the robot: a GP models the log of the
cost over the box, and each proposal maximises the noisy expected improvement (BoTorch's
``qLogNoisyExpectedImprovement``, which accounts for the noise the GP learns), so repeated or noisy
evaluations are handled as a hardware run needs.

* **The space.** The tuner works in the coordinates it is given. The harness gives every tuner the
  controller's search space: log-scaled parameters arrive as their logarithms (``search_view``), so
  the GP and the acquisition work on the log scale the spec asks for. Inside, the box is mapped to
  the unit cube and the outputs are standardised.
* **The cost.** It models ``log(cost)`` (costs span decades; a diverged run's penalty stays finite on
  that scale). A non-finite cost is replaced by the worst finite one seen. Under limits the objective
  already returns the fitness (Deb's rules, :mod:`wmr_gym.constraints`): an infeasible run's fitness sits
  above every feasible cost, so the GP learns the constraint's boundary from it.
* **The design.** ``initial`` scrambled-Sobol points first (None: 2 d + 1), with the warm start's rows
  at their head. A budget at or below the initial design runs the design alone, with no model:
  :meth:`minimum_budget` says so, and the study reports such a cell instead of running it.
* **Its own compute.** One GP fit (warm-started from the last fit's hyperparameters, at most 50 steps
  from there) and one acquisition optimisation per proposal of ``population`` points (q, default 1:
  one trial at a time, as on hardware), on one torch thread (small matrices; the thread count is
  restored after). BO is the tuner of short runs: a proposal costs about half a second at 110 points in
  11 dimensions, so a run of thousands of evaluations is better left to CMA-ES or the gradient tuner.
  The fit keeps at most ``max_points`` points: the best half and the most recent half. ``TunerResult.extra`` reports the
  proposals' mean and maximum seconds.
* **Determinism.** Every random draw of torch (the Sobol design, the MC sampler, the acquisition's
  restarts) runs under ``torch.random.fork_rng`` from seeds drawn from the tuner's own generator. The
  same seed gives the same run, and torch's global generator is left as it was.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from tuners.contract.base import PopulationTuner, check_int_option
from tuners.contract.budget import BudgetedObjective

__all__ = ["BayesianOptimization", "require_botorch"]


def require_botorch():
    """The ``torch`` module once BoTorch imports; an ImportError naming the ``bo`` extra otherwise."""
    try:
        import botorch  # noqa: F401
        import torch
    except ImportError as exc:
        raise ImportError(f"the bo tuner needs the 'bo' extra (BoTorch): pip install -e '.[bo]' ({exc})") from exc
    return torch


@dataclass(frozen=True)
class BOOptions:
    """BO's options: the points per batch, the Sobol start (None: chosen from the dimension), the GP's largest
    training set, and the acquisition's optimiser (restarts, raw samples, Monte Carlo samples)."""

    population: int = 1
    initial: int | None = None
    max_points: int = 160
    restarts: int = 2
    raw_samples: int = 64
    mc_samples: int = 32


class BayesianOptimization(PopulationTuner):
    """GP Bayesian optimisation with noisy expected improvement (module docstring)."""

    name = "bo"
    Options = BOOptions

    def __init__(self, seed: int = 0, **options: Any) -> None:
        require_botorch()
        super().__init__(seed=seed, **options)
        self._hyper: dict | None = None

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        for key, minimum in (("max_points", 4), ("restarts", 1), ("raw_samples", 2), ("mc_samples", 2)):
            check_int_option(options, key, minimum)
        if options["initial"] is not None:
            check_int_option(options, "initial", 1)

    def initial_design(self, d: int) -> int:
        """Points of the initial Sobol design in d dimensions."""
        return int(self.options["initial"] or 2 * d + 1)

    def minimum_budget(self) -> int:
        """The initial design (of 11 dimensions, the paper's, when ``initial`` is None) and one proposal: below
        it a run is the design alone, with no model."""
        return self.initial_design(11) + self.population

    def _start(self, torch, f: BudgetedObjective, bounds: np.ndarray):
        """A run's first step: (lo, span, the initial design in the unit cube, its costs), with no GP fitted yet."""
        lo, span = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
        self._hyper = None
        unit_x = self._design(torch, bounds.shape[0], f.x0, lo, span)
        return lo, span, unit_x, f(lo + unit_x * span)

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        torch = require_botorch()
        lo, span, unit_x, costs = self._start(torch, f, bounds)
        xs, ys, seconds = [unit_x], [costs], []
        while f.remaining > 0:
            t0 = time.perf_counter()
            unit_next = self._propose(torch, np.concatenate(xs), np.concatenate(ys), self.population)
            seconds.append(time.perf_counter() - t0)
            costs = f(lo + unit_next * span)
            xs.append(unit_next)
            ys.append(costs)
        # the tuner's own compute per proposal (GP fit and acquisition), beside the episodes it asked for
        return {
            "initial_design": int(unit_x.shape[0]),
            "proposals": len(seconds),
            "proposal_seconds_mean": float(np.mean(seconds)) if seconds else 0.0,
            "proposal_seconds_max": float(np.max(seconds)) if seconds else 0.0,
        }

    def _seed(self) -> int:
        return int(self.rng.integers(2**31 - 1))

    def _design(self, torch, d: int, x0, lo, span) -> np.ndarray:
        """The initial design in the unit cube: the warm start's rows, then scrambled Sobol points."""
        from torch.quasirandom import SobolEngine

        n = self.initial_design(d)
        with torch.random.fork_rng():
            z = SobolEngine(d, scramble=True, seed=self._seed()).draw(n, dtype=torch.float64).numpy()
        if x0 is not None:
            k = min(len(x0), n)
            z[:k] = (np.asarray(x0[:k], dtype=float) - lo) / np.where(span > 0, span, 1.0)
        return np.clip(z, 0.0, 1.0)

    def _training_set(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """At most ``max_points`` points: the best half and the most recent half."""
        y = np.where(np.isfinite(y), y, np.nan)
        worst = np.nanmax(y) if np.isfinite(y).any() else 1.0
        y = np.where(np.isnan(y), worst, y)
        m = self.options["max_points"]
        if len(y) > m:
            best = np.argsort(y, kind="stable")[: m // 2]
            recent = np.arange(len(y) - (m - m // 2), len(y))
            keep = np.unique(np.concatenate([best, recent]))
            x, y = x[keep], y[keep]
        return x, np.log(np.maximum(y, 1e-300))

    def _propose(self, torch, x: np.ndarray, y: np.ndarray, q: int, region=None) -> np.ndarray:
        """The next q points in the unit cube: the GP of -log(cost), noisy EI maximised (within ``region``)."""
        x, log_cost = self._training_set(x, y)
        seed = self._seed()
        threads = torch.get_num_threads()
        torch.set_num_threads(1)  # small matrices: one thread is fastest, and spares a shared machine
        try:
            return self._fit_and_maximise(torch, x, log_cost, q, seed, region)
        finally:
            torch.set_num_threads(threads)

    def _fit_and_maximise(self, torch, x: np.ndarray, log_cost: np.ndarray, q: int, seed: int, region=None):
        """Fit the GP, then maximise the acquisition over the unit cube, or over ``region(lengthscales)``'s
        (lower, upper) corners when given (the trust region of :class:`TrustRegionBO`)."""
        from botorch.acquisition.logei import qLogNoisyExpectedImprovement
        from botorch.exceptions.warnings import OptimizationWarning
        from botorch.fit import fit_gpytorch_mll
        from botorch.models import SingleTaskGP
        from botorch.models.transforms import Standardize
        from botorch.optim import optimize_acqf
        from botorch.sampling import SobolQMCNormalSampler
        from gpytorch.mlls import ExactMarginalLogLikelihood
        from linear_operator.utils.warnings import NumericalWarning

        with torch.random.fork_rng(), warnings.catch_warnings():
            # BoTorch's own retries (jitter on a nearly singular kernel, a restart of the acquisition's
            # optimiser) are routine here: the run's outcome is what counts, and it is recorded
            warnings.filterwarnings("ignore", category=NumericalWarning)
            warnings.filterwarnings("ignore", category=OptimizationWarning)
            warnings.filterwarnings("ignore", message="Optimization failed", category=RuntimeWarning)
            torch.manual_seed(seed)  # inside the fork: the global generator is restored on exit
            tx = torch.as_tensor(x, dtype=torch.float64)
            ty = torch.as_tensor(-log_cost, dtype=torch.float64).unsqueeze(-1)
            model = SingleTaskGP(tx, ty, outcome_transform=Standardize(m=1))
            fit_options = None
            if self._hyper is not None:  # the last fit's hyperparameters: a warm start, a few steps from there
                model.load_state_dict(self._hyper, strict=False)
                fit_options = {"options": {"maxiter": 50}}
            fit_gpytorch_mll(ExactMarginalLogLikelihood(model.likelihood, model), optimizer_kwargs=fit_options)
            self._hyper = {k: v for k, v in model.state_dict().items() if "outcome_transform" not in k}
            sampler = SobolQMCNormalSampler(torch.Size([self.options["mc_samples"]]), seed=seed)
            acq = qLogNoisyExpectedImprovement(model, X_baseline=tx, sampler=sampler, prune_baseline=True)
            if region is None:
                unit = torch.stack([torch.zeros(x.shape[1]), torch.ones(x.shape[1])]).to(torch.float64)
            else:
                kernel = getattr(model.covar_module, "base_kernel", model.covar_module)
                lower, upper = region(kernel.lengthscale.detach().numpy().ravel().astype(float))
                unit = torch.as_tensor(np.stack([lower, upper]), dtype=torch.float64)
            candidate, _ = optimize_acqf(
                acq,
                bounds=unit,
                q=q,
                num_restarts=self.options["restarts"],
                raw_samples=self.options["raw_samples"],
                options={"seed": seed, "maxiter": 50},
            )
        return np.clip(candidate.detach().numpy().astype(float), 0.0, 1.0)
