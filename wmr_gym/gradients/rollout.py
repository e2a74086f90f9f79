"""Value and gradient of a batch of closed-loop runs: the complex-step rollout (docs/design.md#exact-gradients).

For n parameter vectors of dimension d, one call runs n x d complex rollouts of the
compiled complex loop (:func:`wmr_gym.gradients.complex_step.complex_loop`; grouped by
:func:`twin_rollouts`), run i in direction j starting from the per-run constants
``c(theta_i) + i h dc/dtheta_j``; the value, exactly what the objective returns, is the
real part of each run's first direction (with the numpy backend, a plain rollout):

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
from wmr_gym.jit import resolve_backend
from wmr_gym.loops.compiled import loop_scalars, outputs_from_accumulators, with_tail_rows
from wmr_gym.loops.layout import (
    ACC_ALIVE,
    ACC_EFFORT,
    ACC_PEAK_U,
    ACC_PEAK_X,
    ACC_SQ,
    ACC_WIDTH,
    REC_WIDTH,
)
from wmr_gym.lqr import skip_solve

__all__ = ["Gradient", "value_and_grad", "twin_rollouts", "STEP", "FD_STEP"]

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
    m points the direction it serves (``direction``, flat index i * d + j, ascending, at least two points
    each) and its ``weight`` (1 / step)."""

    points: np.ndarray
    direction: np.ndarray
    weight: np.ndarray

    def apply(self, values: np.ndarray, n_directions: int) -> np.ndarray:
        """The derivative (n * d, p) of per-point values (m, p); exactly 0 in a column no point moves."""
        out = np.zeros((n_directions, values.shape[1]))
        moving = np.flatnonzero(np.any(values != values[:1], axis=0))
        if moving.size:
            starts = np.flatnonzero(np.r_[True, self.direction[1:] != self.direction[:-1]])
            out[:, moving] = np.add.reduceat(self.weight[:, None] * values[:, moving], starts, axis=0)
        return out


#: The stencils (offset in steps, weight times the step): central; three points forward; three backward.
_RULES = np.array(
    [
        [[-1.0, -0.5], [1.0, 0.5], [0.0, 0.0]],
        [[1.0, -2.5], [2.0, 4.0], [3.0, -1.5]],
        [[-1.0, 2.5], [-2.0, -4.0], [-3.0, 1.5]],
    ]
)
_RULE_POINTS = np.array([2, 3, 3])


def _stencil(spec, theta: np.ndarray) -> Stencil:
    """Two points a direction (central) where the domain allows; else three on the open side, none at theta."""
    n, d = theta.shape
    step = FD_STEP * np.maximum(1.0, np.abs(theta))
    lo = np.array([iv.lo for iv in spec.intervals])
    hi = np.array([iv.hi for iv in spec.intervals])
    central = (theta - 2 * step > lo) & (theta + 2 * step < hi)
    forward = theta + 3 * step <= hi
    rule = np.where(central, 0, np.where(forward, 1, 2)).ravel()
    counts = _RULE_POINTS[rule]
    direction = np.repeat(np.arange(n * d), counts)
    position = np.arange(direction.size) - np.repeat(np.cumsum(counts) - counts, counts)
    offset, w = _RULES[rule[direction], position].T
    flat_step = step.ravel()[direction]
    points = theta[direction // d].copy()
    points[np.arange(direction.size), direction % d] += offset * flat_step
    return Stencil(points, direction, w / flat_step)


def _kernels(controller, batch):
    """The controller's laws for runs that start as the batch's first run does (one task, one plant)."""
    x = np.repeat(batch.x0[:1], controller.n_runs, axis=0)
    return controller.kernels(dt=batch.dt, horizon=batch.t.size * batch.dt, x=x)


def constant_tangents(problem, theta: np.ndarray, batch, nominal=None):
    """(kin, dyn) LawKernels at theta and the tangents of their rows (n, d, P) and states (n, d, S);
    ``nominal``: the controller built at theta, if the caller has it."""
    n, d = theta.shape
    nominal = problem.build(theta) if nominal is None else nominal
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
    from wmr_gym.simulator import _prepared, loop_inputs

    off = problem.start_offset(offsets)
    off = off if off is None or np.ndim(off) == 1 else np.repeat(off, d, axis=0)
    rep_seeds = None if seeds is None else [s for s in seeds for _ in range(d)]
    rep_plants = problem.plant if plants is None else [pl for pl in plants for _ in range(d)]
    batch, inputs = _prepared(n * d, problem.task, problem.robot, rep_plants, problem.sim, rep_seeds, off)
    refs, ints, reals, scal, plant, act, noise = (inputs or loop_inputs(batch, problem.sim)).kernel_arrays
    return batch, (refs, ints, reals, loop_scalars(scal, _plant_kernel(batch)), plant, act, noise)


def _real_where_constant(arr: np.ndarray) -> np.ndarray:
    """``arr`` as the twins should read it: real if no imaginary part is set (a product with it is then two
    real multiplications, not a complex product; measured 3-7 % of the twin loop on the paper's pair)."""
    return np.ascontiguousarray(arr.real) if not np.any(arr.imag) else arr


def twin_rollouts(loop, laws, runs, scal: np.ndarray) -> np.ndarray:
    """The complex accumulators (m, ACC_WIDTH) of m complex runs, grouped by which law's rows move.

    ``laws`` = (kin_p, kin_s, dyn_p, dyn_s), complex (m, .) rows; ``runs`` = (refs, ints, reals, plant, act,
    noise) as the loop takes them (``refs`` shared, the others one row a run). A direction that moves only
    the kinematic law's constants (a FOPID gain or order) leaves the dynamic law's rows real, and the other
    way round (the LQR weights): each group runs with the rows that do not move passed as real arrays, one
    loop call a group (numba compiles one specialisation per pattern). The states are always complex (the
    errors carry every direction).
    """
    kin_p, kin_s, dyn_p, dyn_s = laws
    refs, ints, reals, plant, act, noise = runs
    m = kin_p.shape[0]
    pattern = np.any(kin_p.imag != 0, axis=1) * 2 + np.any(dyn_p.imag != 0, axis=1) + np.any(plant.imag, axis=1) * 4
    acc = np.zeros((m, ACC_WIDTH), dtype=np.complex128)
    for code in np.unique(pattern):
        rows = np.flatnonzero(pattern == code)
        sub = np.zeros((rows.size, ACC_WIDTH), dtype=np.complex128)
        rec = np.zeros((rows.size, 0, REC_WIDTH), dtype=np.complex128)
        real = _real_where_constant
        loop(real(kin_p[rows]), kin_s[rows], real(dyn_p[rows]), dyn_s[rows], refs, ints[rows], reals[rows], scal,
             real(plant[rows]), act[rows], noise[rows], sub, rec)  # fmt: skip
        acc[rows] = sub
    return acc


def _twin_result(problem, acc: np.ndarray, seeds, plants, offsets):
    """The plain rollouts' SimResult from the real parts of the twins' accumulators (one row a run).

    The twins compute every real part as the float kernel does (first-order products and quotients, real
    parts of the transcendental twins by the same calls, every branch on the real part), so these are the
    plain loop's accumulators bit for bit (a test holds every differentiable controller to it), and the
    value costs no rollout of its own.
    """
    from wmr_gym.simulator import _prepared, batch_result

    plant = problem.plant if plants is None else plants
    off = problem.start_offset(offsets)
    batch, _ = _prepared(acc.shape[0], problem.task, problem.robot, plant, problem.sim, seeds, off)
    out = outputs_from_accumulators(np.ascontiguousarray(acc.real))
    if problem.clock is not None:
        problem.clock.episodes += acc.shape[0]
    return batch_result(out, batch, problem.sim)


def value_and_grad(problem, theta: np.ndarray, *, seeds=None, plants=None, offsets=None) -> Gradient:
    """Costs (n,) and gradients (n, d) of the checked parameters ``theta`` (n, d) on ``problem``.

    ``seeds``, ``plants`` and ``offsets`` (one per run, as :meth:`TuningProblem.run` takes them) give each
    run its own noise, plant and initial offset (the robust objective's scenarios).
    """
    n, d = theta.shape
    controller = problem.build(theta)
    twin_value = resolve_backend(problem.backend) == "compiled"
    if not twin_value:  # the numpy loop's value differs from the compiled one's in the last bits: run it
        result = problem.run(controller, seeds=seeds, plant=plants, initial_offset=offsets)
    t0 = time.perf_counter()
    batch, (refs, ints, reals, scal, plant, act, noise) = _complex_inputs(problem, n, d, seeds, plants, offsets)
    kin, dyn, (dkp, dks, ddp, dds) = constant_tangents(problem, theta, batch, controller)

    def lift(base: np.ndarray, tangent: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray((base[:, None, :] + 1j * STEP * tangent).reshape(n * d, -1))

    loop = complex_loop(kin.step, dyn.step, _plant_kernel(batch))
    laws = (lift(kin.params, dkp), lift(kin.state, dks), lift(dyn.params, ddp), lift(dyn.state, dds))
    refs = with_tail_rows(refs, kin.tail_memory)
    acc = twin_rollouts(loop, laws, (refs, ints, reals, plant, act, noise), scal)
    if twin_value:
        result = _twin_result(problem, acc[::d], seeds, plants, offsets)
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
    loop = complex_loop(kin.step, dyn.step, _plant_kernel(batch))
    c = np.complex128
    laws = (kin.params.astype(c), kin.state.astype(c), dyn.params.astype(c), dyn.state.astype(c))
    refs = with_tail_rows(refs, kin.tail_memory)
    acc = twin_rollouts(loop, laws, (refs, ints, reals, plant_c, act, noise), scal)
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
