"""What ``wmrtrack tune`` says beside its verdict: the objective it tunes, gains on a bound, and measured remedies.

* :func:`job_objective`: the job's objective (the nominal robot, the noisy twin, or the robust mean over
  ``robust.scenarios`` robots).
* :func:`bound_warnings`: tuned parameters within 1 % of a bound of the search box (widen it with ``search:``).
* :func:`remedies`: when the verdict is NOT READY, what would pass, measured on this robot: the margins left
  on each bar, the same gains on a slower path, and the other candidate controllers tuned briefly with the same
  tuner, each with its verdict.
* :func:`choose`: of several tuned candidates (``controller: auto``), the one that passes with the best margin.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from tuners.contract.registry import make_tuner
from wmr_gym import Objective, PathTask, PlantOptions, controller_spec
from wmr_gym.objective import NoisyObjective, RobustObjective
from wmr_gym.problem_file import AUTO_CANDIDATES, TuningJob
from wmr_gym.runtime.verdict import Verdict, judge, max_speed
from wmr_gym.tasks.scenarios import ScenarioDistribution

__all__ = ["Candidate", "bound_warnings", "choose", "job_objective", "remedies", "retarget", "slower"]

#: A tuned parameter this close to a bound, as a fraction of the box's width, is said to sit on it.
BOUND_FRACTION = 0.01
#: The speed (and acceleration) factors a NOT READY verdict tries with the same gains.
SLOWER = (0.75, 0.5)
#: A candidate controller tuned for a remedy gets this fraction of the job's budget (at least 20 evaluations).
BRIEF_FRACTION = 0.2


def job_objective(job: TuningJob):
    """The job's objective: the nominal robot's cost (with the motors' constraint), the noisy twin, or the robust
    cost over ``job.robust_scenarios`` robots within the verdict's ranges."""
    if job.noisy:
        return NoisyObjective(job.problem, seed=job.seed, constraints=job.constraints)
    if not job.robust_scenarios:
        return Objective(job.problem, seed=job.seed, constraints=job.constraints)
    p, v = job.problem.plant, job.verdict
    scenarios = ScenarioDistribution(
        mass_factor=(1 - v.mass, 1 + v.mass),
        inertia_factor=(1 - v.inertia, 1 + v.inertia),
        friction_factor=(1 - v.friction, 1 + v.friction),
        torque_limit=None if p.torque_limit is None else (p.torque_limit, p.torque_limit),
        pose_noise_sd=(p.pose_noise_sd, p.pose_noise_sd),
        velocity_noise_sd=(p.velocity_noise_sd, p.velocity_noise_sd),
        disturbance_torque=(p.disturbance_torque, p.disturbance_torque),
    )
    base = replace(job.problem, plant=PlantOptions(model=p.model, model_params=p.model_params))
    return RobustObjective(base, scenarios, job.robust_scenarios, risk=job.risk, seed=job.seed)


def bound_warnings(job: TuningJob, params: np.ndarray) -> list[str]:
    """One line per tuned parameter within :data:`BOUND_FRACTION` of the box's width from a bound."""
    box, names = np.asarray(job.problem.bounds, dtype=float), job.problem.controller.param_names
    width = box[:, 1] - box[:, 0]
    out = []
    for i, (name, value) in enumerate(zip(names, params, strict=True)):
        for side, bound in (("lower", box[i, 0]), ("upper", box[i, 1])):
            if abs(value - bound) <= BOUND_FRACTION * width[i]:
                out.append(
                    f"{name} = {value:.6g} sits on its {side} bound {bound:g} (within 1 % of the box): the best gains "
                    f"may lie beyond it; widen the box with `search: {{{name}: [low, high]}}`"
                )
    return out


def retarget(job: TuningJob, controller: str) -> TuningJob:
    """The same job with another controller (its own search box)."""
    return replace(job, problem=replace(job.problem, controller=controller_spec(controller), bounds=None))


def slower(job: TuningJob, factor: float) -> TuningJob | None:
    """The job on its path driven ``factor`` times as fast (speed and acceleration), or None when the path's own
    times fix the speed (a ``t`` column) or it is a built-in task."""
    task = job.problem.task
    if not isinstance(task, PathTask) or task.speed is None:
        return None
    moved = PathTask(
        task.points, speed=task.speed * factor, accel=task.accel * factor, smoothing=task.smoothing, hold=task.hold
    )
    return replace(job, problem=replace(job.problem, task=moved))


@dataclass(frozen=True)
class Candidate:
    """A controller tuned (briefly or within ``auto``'s share of the budget), with its verdict."""

    controller: str
    params: np.ndarray
    cost: float
    verdict: Verdict


def tune_briefly(job: TuningJob, budget: int) -> Candidate:
    """Tune ``job``'s controller with its tuner for ``budget`` evaluations, and judge the best gains."""
    objective = job_objective(job)
    result = make_tuner(job.tuner, seed=job.seed).minimize(objective, objective.bounds, budget)
    best = np.asarray(result.best_x, dtype=float)
    return Candidate(job.problem.controller.name, best, float(result.best_cost), judge(job, best))


def choose(candidates: list[Candidate]) -> tuple[Candidate, list[str]]:
    """The candidate that passes with the best margin (else the best margin of all), and why, one line each."""
    passing = [c for c in candidates if c.verdict.ok]
    pool = passing or candidates
    best = max(pool, key=lambda c: c.verdict.margin)  # max keeps the first of a tie
    lines = [
        f"{c.controller:<22} {'READY' if c.verdict.ok else 'NOT READY':<9}  margin {c.verdict.margin:+.2f}, "
        f"cost {c.cost:.4g}"
        for c in candidates
    ]
    why = "passes every check with the best margin" if passing else "no candidate passes: the best margin of all"
    lines.append(f"chosen: {best.controller} ({why})")
    return best, lines


def _margin_lines(job: TuningJob, verdict: Verdict) -> list[str]:
    v, speed = job.verdict, max_speed(job)
    out = []
    for c in verdict.checks:
        parts = [f"RMS {100 * c.worst_rms:.2f} of {100 * v.max_rms_error:.2f} cm"]
        if job.max_torque is not None:
            parts.append(f"at the torque limit {c.worst_saturation:.0%} of the time (bar {v.max_saturation:.0%})")
        if speed is not None:
            parts.append(f"wheel speed {c.worst_wheel_speed:.3g} of {speed:g} rad/s")
        out.append(f"margins, {c.name}: " + ", ".join(parts) + f" (smallest margin {c.margin:+.2f})")
    return out


def remedies(job: TuningJob, params: np.ndarray, verdict: Verdict, *, others: bool = True) -> tuple[str, ...]:
    """Measured remedies for a NOT READY verdict (module docstring); empty when it is READY. ``others``: also tune
    the other candidate controllers briefly (``controller: auto`` has tuned them already)."""
    if verdict.ok:
        return ()
    lines = _margin_lines(job, verdict)
    tried = []
    for factor in SLOWER:
        moved = slower(job, factor)
        if moved is None:
            break
        again = judge(moved, params)
        tried.append(f"{factor:g} x ({moved.problem.task.speed:.3g} m/s)")
        if again.ok:
            lines.append(
                f"remedy, measured: path.speed {moved.problem.task.speed:.3g} and path.accel "
                f"{moved.problem.task.accel:.3g} ({factor:g} x) pass with these gains (margin {again.margin:+.2f})"
            )
            break
    else:
        if tried:
            lines.append(f"a slower path does not pass with these gains (tried {', '.join(tried)}); tune it slower")
    budget = max(20, int(BRIEF_FRACTION * job.budget))
    for name in [c for c in AUTO_CANDIDATES if c != job.problem.controller.name] if others else []:
        try:
            other = tune_briefly(retarget(job, name), budget)
        except (ValueError, RuntimeError) as exc:  # a tuner that cannot run this controller (no gradient, say)
            lines.append(f"remedy: controller: {name} could not be tuned with {job.tuner}: {exc}")
            continue
        state = "READY" if other.verdict.ok else "NOT READY"
        worst = max(c.worst_rms for c in other.verdict.checks)
        lines.append(
            f"remedy, measured: controller: {name}, tuned for {budget} evaluations, is {state} "
            f"(margin {other.verdict.margin:+.2f}, worst RMS {100 * worst:.2f} cm)"
        )
    return tuple(lines)
