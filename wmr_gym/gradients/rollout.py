"""Value and gradient of a batch of closed-loop runs: the complex-step rollout (docs/design.md §18).

For n parameter vectors of dimension d, one call runs n plain rollouts (the value,
exactly what the objective returns) and n x d complex rollouts in one batch of the
compiled complex loop (:func:`wmr_gym.gradients.complex_step.complex_loop`), run i in
direction j starting from the per-run constants ``c(theta_i) + i h dc/dtheta_j``:

* the constants the laws read (their packed rows: gains, the fractional operators'
  quadrature weights, the LQR gain K) are differentiated outside the loop. K
  exactly, through the Riccati equation (one Lyapunov solve a run:
  :func:`wmr_gym.lqr.lqr_gain_tangents`); every other packed constant by a central
  difference of the controller's build with step ``1e-6 max(1, |theta_j|)``
  (one-sided, three points, away from a domain bound within reach), which is
  exact for the constants that are linear in the parameters (the gains
  themselves) up to rounding, and ~1e-10 relative for the quadrature weights'
  dependence on the orders lambda and mu (smooth: powers and the sine of the order);
* everything that happens in the 3,000 steps of the loop is differentiated by the
  complex step, to machine precision.

A run that diverges gets a zero gradient (its cost is the divergence penalty,
piecewise constant in the parameters) and a flag; a saturated input contributes
the derivative of the branch it is on. Nothing is NaN.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

import numpy as np

from wmr_gym.gradients.complex_step import complex_loop
from wmr_gym.loops.compiled import loop_scalars
from wmr_gym.loops.layout import ACC_ALIVE, ACC_EFFORT, ACC_PEAK_U, ACC_PEAK_X, ACC_SQ, ACC_WIDTH, REC_WIDTH
from wmr_gym.lqr import skip_solve

__all__ = ["Gradient", "value_and_grad", "STEP", "FD_STEP"]

#: The complex step h: far below any rounding of the real part.
STEP = 1e-30
#: The relative finite-difference step of the per-run constants (other than K).
FD_STEP = 1e-6


@dataclass(frozen=True)
class Gradient:
    """The value and gradient of a batch: ``cost`` (n,), ``grad`` (n, d), ``diverged`` (n,) (gradient 0 there),
    ``metric_grads`` {metric: (n, d)} the gradients of the constraint metrics (peaks, effort), ``result`` the
    plain rollouts' SimResult."""

    cost: np.ndarray
    grad: np.ndarray
    diverged: np.ndarray
    result: object
    metric_grads: dict


def _cost_slope(acc: np.ndarray, steps: np.ndarray, sim) -> np.ndarray:
    """d cost of each complex run from its accumulators (the cost of :func:`wmr_gym.cost.tracking_cost`)."""
    mse = acc[:, ACC_SQ : ACC_SQ + 3] / steps[:, None]
    return (mse @ np.asarray(sim.mse_weights) + sim.effort_weight * acc[:, ACC_EFFORT] / (4 * steps)).imag / STEP


def _metric_slopes(acc: np.ndarray, steps: np.ndarray) -> dict[str, np.ndarray]:
    """d metric (n * d,) of every constraint metric, from the complex accumulators; a peak's is its argmax's."""

    def peak(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.where(a.real >= b.real, a.imag, b.imag) / STEP

    u = acc[:, ACC_PEAK_U : ACC_PEAK_U + 4]
    return {
        "peak_force": peak(u[:, 0], u[:, 1]),
        "peak_torque": peak(u[:, 2], u[:, 3]),
        "peak_speed": acc[:, ACC_PEAK_X].imag / STEP,
        "peak_turn_rate": acc[:, ACC_PEAK_X + 1].imag / STEP,
        "effort": acc[:, ACC_EFFORT].imag / (4 * steps) / STEP,
    }


@dataclass(frozen=True)
class Stencil:
    """Where the build is evaluated for the constants' derivatives: ``points`` (m, d), and for each of the
    m points the direction it serves (``direction``, flat index i * d + j) and its ``weight`` (1 / step)."""

    points: np.ndarray
    direction: np.ndarray
    weight: np.ndarray

    def apply(self, values: np.ndarray, n_directions: int) -> np.ndarray:
        """The derivative (n * d, p) of per-point values (m, p)."""
        out = np.zeros((n_directions, values.shape[1]))
        np.add.at(out, self.direction, self.weight[:, None] * values)
        return out


def _stencil(spec, theta: np.ndarray) -> Stencil:
    """Two points a direction (central) where the domain allows; else three on the open side, none at theta."""
    n, d = theta.shape
    step = FD_STEP * np.maximum(1.0, np.abs(theta))
    lo = np.array([iv.lo for iv in spec.intervals])
    hi = np.array([iv.hi for iv in spec.intervals])
    central = (theta - 2 * step > lo) & (theta + 2 * step < hi)
    forward = theta + 3 * step <= hi
    points, direction, weight = [], [], []
    for i in range(n):
        for j in range(d):
            if central[i, j]:
                rule = ((-1.0, -0.5), (1.0, 0.5))
            elif forward[i, j]:
                rule = ((1.0, -2.5), (2.0, 4.0), (3.0, -1.5))
            else:
                rule = ((-1.0, 2.5), (-2.0, -4.0), (-3.0, 1.5))
            for offset, w in rule:
                x = theta[i].copy()
                x[j] += offset * step[i, j]
                points.append(x)
                direction.append(i * d + j)
                weight.append(w / step[i, j])
    return Stencil(np.array(points), np.array(direction), np.array(weight))


def _kernels(controller, batch):
    """The controller's laws for runs that start as the batch's first run does (one task, one plant)."""
    x = np.repeat(batch.x0[:1], controller.n_runs, axis=0)
    return controller.kernels(dt=batch.dt, horizon=batch.t.size * batch.dt, x=x)


def constant_tangents(problem, theta: np.ndarray, batch):
    """(kin, dyn) LawKernels at theta and the tangents of their rows (n, d, P) and states (n, d, S)."""
    n, d = theta.shape
    nominal = problem.build(theta)
    kin, dyn = _kernels(nominal, batch)
    stencil = _stencil(problem.controller, theta)
    exact_k = hasattr(getattr(nominal, "dynamic", None), "gain_tangents")
    with skip_solve() if exact_k else contextlib.nullcontext():  # K's tangent is solved for exactly below
        perturbed = problem.build(stencil.points)
    kin_p, dyn_p = _kernels(perturbed, batch)

    def tangent(arr: np.ndarray) -> np.ndarray:
        return stencil.apply(arr.reshape(arr.shape[0], -1), n * d).reshape(n, d, -1)

    tangents = [tangent(kin_p.params), tangent(kin_p.state), tangent(dyn_p.params), tangent(dyn_p.state)]
    law = getattr(nominal, "dynamic", None)
    if exact_k:  # the LQR gain K: exact, through the Riccati equation
        dq = tangent(perturbed.dynamic.q_diag)
        dr = tangent(perturbed.dynamic.r_diag)
        tangents[2][:, :, law.K_COLUMNS] = law.gain_tangents(dq, dr)
    return kin, dyn, tangents


def _plant_kernel(batch):
    """The compiled step of the batch's plant model; a numpy-only plant (MuJoCo) has no gradient here."""
    if batch.advance.kernel is None:
        raise ValueError(f"the plant {batch.plant_model!r} has no compiled step, so no exact gradient")
    return batch.advance.kernel


def _complex_inputs(problem, n: int, d: int, seeds, plants, offsets):
    """The loop's arrays for n x d runs: run i's seed, plant and offset repeated for its d directions."""
    from wmr_gym.simulator import _loop_inputs, _prepared

    off = np.zeros(3) if problem.initial_offset is None else np.asarray(problem.initial_offset, dtype=float)
    if offsets is not None:
        off = off + np.asarray(offsets, dtype=float)
    off = None if not np.any(off) else (np.repeat(np.atleast_2d(off), d, axis=0) if np.ndim(off) == 2 else off)
    rep_seeds = None if seeds is None else [s for s in seeds for _ in range(d)]
    rep_plants = problem.plant if plants is None else [pl for pl in plants for _ in range(d)]
    batch, inputs = _prepared(n * d, problem.task, problem.robot, rep_plants, problem.sim, rep_seeds, off)
    refs, ints, reals, scal, plant, act, noise = (inputs or _loop_inputs(batch, problem.sim)).kernel_arrays
    return batch, (refs, ints, reals, loop_scalars(scal, _plant_kernel(batch)), plant, act, noise)


def value_and_grad(problem, theta: np.ndarray, *, seeds=None, plants=None, offsets=None) -> Gradient:
    """Costs (n,) and gradients (n, d) of the checked parameters ``theta`` (n, d) on ``problem``.

    ``seeds``, ``plants`` and ``offsets`` (one per run, as :meth:`TuningProblem.run` takes them) give each
    run its own noise, plant and initial offset (the robust objective's scenarios).
    """
    n, d = theta.shape
    result = problem.run(problem.build(theta), seeds=seeds, plant=plants, initial_offset=offsets)
    t0 = time.perf_counter()
    batch, (refs, ints, reals, scal, plant, act, noise) = _complex_inputs(problem, n, d, seeds, plants, offsets)
    kin, dyn, (dkp, dks, ddp, dds) = constant_tangents(problem, theta, batch)

    def lift(base: np.ndarray, tangent: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray((base[:, None, :] + 1j * STEP * tangent).reshape(n * d, -1))

    acc = np.zeros((n * d, ACC_WIDTH), dtype=np.complex128)
    rec = np.zeros((n * d, 0, REC_WIDTH), dtype=np.complex128)
    loop = complex_loop(kin.step, dyn.step, _plant_kernel(batch))
    loop(lift(kin.params, dkp), lift(kin.state, dks), lift(dyn.params, ddp), lift(dyn.state, dds),
         refs.astype(np.complex128), ints, reals.astype(np.complex128), scal, plant, act, noise, acc, rec)  # fmt: skip
    steps = np.broadcast_to(batch.run_steps, (n * d,)).astype(float)
    slope = _cost_slope(acc, steps, problem.sim)
    alive = acc[:, ACC_ALIVE].real != 0.0
    grad = np.where(alive & np.isfinite(slope), slope, 0.0).reshape(n, d)
    grad[result.diverged] = 0.0
    metric_grads = {}
    for name, m in _metric_slopes(acc, steps).items():
        g = np.where(alive & np.isfinite(m), m, 0.0).reshape(n, d)
        g[result.diverged] = 0.0
        metric_grads[name] = g
    if problem.clock is not None:  # the derivative's simulation is the simulator's time too (the study's clock)
        problem.clock.seconds += time.perf_counter() - t0
    return Gradient(result.cost, grad, result.diverged.copy(), result, metric_grads)


#: The plant parameters whose error :func:`plant_sensitivity` differentiates (factors on the nominal robot).
PLANT_FACTORS = ("mass_factor", "inertia_factor", "friction_factor")


def plant_sensitivity(problem, theta: np.ndarray, factors: tuple[str, ...] = PLANT_FACTORS) -> np.ndarray:
    """d cost / d factor (n, F) at the problem's plant, for fixed controller parameters ``theta`` (n, d).

    The controller keeps its nominal model; only the simulated plant moves (a model error). The plant's packed
    step (for eq. 22: exp(a h), phi, B of :class:`wmr_gym.plants.paper.Eq22Step`) is differentiated in each
    factor by a central
    difference (step 1e-6, a per-run constant), the 3,000 steps by the complex step.
    """
    from dataclasses import replace

    from wmr_gym.simulator import plant_step

    n, f = theta.shape[0], len(factors)
    if problem.plant.noisy:
        raise ValueError("plant_sensitivity: a noisy plant has no gradient here; use a noise-free plant")
    batch, (refs, ints, reals, scal, plant, act, noise) = _complex_inputs(problem, n, f, None, None, None)
    dt, h = batch.dt, 1e-6
    tangents = []
    for name in factors:
        value = getattr(problem.plant, name)
        up = plant_step(problem.robot, replace(problem.plant, **{name: value + h}), dt).packed(1)[0]
        down = plant_step(problem.robot, replace(problem.plant, **{name: value - h}), dt).packed(1)[0]
        tangents.append((up - down) / (2 * h))
    plant_c = plant.astype(np.complex128) + 1j * STEP * np.tile(np.array(tangents), (n, 1))
    kin, dyn = _kernels(problem.build(np.repeat(theta, f, axis=0)), batch)
    acc = np.zeros((n * f, ACC_WIDTH), dtype=np.complex128)
    rec = np.zeros((n * f, 0, REC_WIDTH), dtype=np.complex128)
    loop = complex_loop(kin.step, dyn.step, _plant_kernel(batch))
    c = np.complex128
    loop(kin.params.astype(c), kin.state.astype(c), dyn.params.astype(c), dyn.state.astype(c), refs.astype(c),
         ints, reals.astype(c), scal, plant_c, act, noise, acc, rec)  # fmt: skip
    slope = _cost_slope(acc, np.broadcast_to(batch.run_steps, (n * f,)).astype(float), problem.sim)
    alive = acc[:, ACC_ALIVE].real != 0.0
    return np.where(alive, slope, 0.0).reshape(n, f)


def fitness_gradient(out: Gradient, constraints, worst_cost: float) -> np.ndarray:
    """The gradient (n, d) of the constrained fitness (:mod:`wmr_gym.constraints`) where it is differentiable.

    Feasibility (Deb): a feasible run's is the cost's; an infeasible run's is that of ``ceiling + violation``,
    the sum over the violated limits of d metric / limit. Penalty: the product rule on
    ``cost (1 + w violation)``. At a limit (violation exactly 0) the feasible side's is taken.
    """
    from wmr_gym.constraints import assess_result

    judged = assess_result(out.result, constraints, worst_cost)
    dv = np.zeros_like(out.grad)
    for j, (name, limit) in enumerate(constraints.limits):
        violated = judged.violations[:, j] > 0
        dv += np.where(violated[:, None], out.metric_grads[name] / limit, 0.0)
    if constraints.handling == "feasibility":
        return np.where((judged.violation > 0)[:, None], dv, out.grad)
    w = constraints.penalty_weight
    return out.grad * (1.0 + w * judged.violation)[:, None] + judged.cost[:, None] * w * dv
