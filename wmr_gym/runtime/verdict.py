"""Will tuned gains hold on the robot? The checks after ``wmrtrack tune`` (docs/tune-your-robot.md).

A tuned cost says how well the gains track the one simulated robot they were tuned on.
A robot's owner needs to know more before putting them on hardware, so the gains are
scored three ways, each a :class:`Check`:

* ``nominal``: the problem file's own robot, plant and path;
* ``mujoco``: the same robot as a MuJoCo model (wheels on a floor with friction), when the
  ``mujoco`` extra is installed and the problem is not MuJoCo's already;
* ``perturbed``: N robots whose mass, body inertia and friction are drawn uniformly within the
  file's +- fractions (the controller still designs with the nominal values), from the job's seed.

A run passes when it does not diverge, stays within the motors' torque (its commanded peak, when the
plant does not saturate), holds a motor at its limit for at most ``verdict.max_saturation`` of the time
(a loop that chatters between the limits tracks in simulation and wears out a gearbox), keeps its simulated
wheel speeds within ``motors.max_speed`` (when the file gives it), and tracks within
``verdict.max_rms_error`` of RMS position error. A check that cannot run (MuJoCo without its extra) is
named on a ``SKIPPED`` line, never dropped in silence. :meth:`Verdict.margin` is the smallest margin left
on any bar (1: none used, 0: at a bar, < 0: past one), by which ``controller: auto`` ranks candidates.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from wmr_gym.config import PlantOptions
from wmr_gym.problem import TuningProblem
from wmr_gym.simulator import SimResult

if TYPE_CHECKING:  # the job's type only: wmr_gym.problem_file sits above the runtime layer
    from wmr_gym.problem_file import TuningJob

__all__ = ["Check", "Verdict", "judge", "max_speed", "perturbed_plants", "saturation", "wheel_speed"]


@dataclass(frozen=True)
class Check:
    """One check: its name, its runs, how many passed, the worst RMS error (m) and peak torque (N m)."""

    name: str
    runs: int
    passed: int
    diverged: int
    worst_rms: float
    worst_peak_torque: float
    worst_saturation: float = 0.0
    worst_wheel_speed: float = 0.0
    margin: float = 1.0
    note: str = ""

    @property
    def ok(self) -> bool:
        return self.passed == self.runs

    def line(self) -> str:
        status = "PASS" if self.ok else "FAIL"
        rms = "diverged" if not np.isfinite(self.worst_rms) else f"RMS error {100 * self.worst_rms:.2f} cm"
        worst = "" if self.runs == 1 else "worst "
        head = f"{self.name:<10} {status}  {self.passed}/{self.runs} pass; {worst}{rms}"
        tail = f", {worst}peak torque {self.worst_peak_torque:.3g} N m"
        extra = f", {self.diverged} diverged" if self.diverged and self.runs > 1 else ""
        if self.worst_saturation > 0:
            extra += f", {worst}at the torque limit {self.worst_saturation:.0%} of the time"
        if self.worst_wheel_speed > 0:
            extra += f", {worst}wheel speed {self.worst_wheel_speed:.3g} rad/s"
        return head + tail + extra + (f" ({self.note})" if self.note else "")


@dataclass(frozen=True)
class Verdict:
    """The checks and the conclusion."""

    checks: tuple[Check, ...]
    skipped: tuple[str, ...] = ()
    #: The recorded runs of the one-robot checks (``nominal``, ``mujoco``), which ``tune`` writes as rosbag2.
    runs: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    @property
    def margin(self) -> float:
        """The smallest margin of any check (module docstring)."""
        return min(c.margin for c in self.checks)

    def lines(self) -> list[str]:
        out = [c.line() for c in self.checks] + list(self.skipped)
        failed = [c.name for c in self.checks if not c.ok]
        if failed:
            out.append(
                f"verdict    NOT READY: {', '.join(failed)} failed; the measured remedies follow, and are in report.md"
            )
        else:
            out.append("verdict    READY for a first trial on the robot (start slow, with a hand on the stop)")
        return out


def saturation(result: SimResult, torque_limit: float | None) -> np.ndarray:
    """Per run, the fraction of control samples at which a wheel's torque is at the limit (within 1 %); needs
    traces. 0 without a limit."""
    if torque_limit is None:
        return np.zeros(len(result))
    at_limit = np.abs(result.traces.torques).max(axis=2) >= 0.99 * torque_limit
    return at_limit.mean(axis=1)


def wheel_speed(result: SimResult) -> np.ndarray:
    """Per run, the largest |wheel speed| of the traces, rad/s (needs traces)."""
    return np.abs(result.traces.wheel_speeds).max(axis=(1, 2))


def _margins(job: TuningJob, result: SimResult, rms, sat, wheels) -> np.ndarray:
    """Per run, the smallest fraction left of a bar: RMS error, saturation, torque (constrained), wheel speed."""
    v, limit, speed = job.verdict, job.max_torque, max_speed(job)
    left = [1.0 - rms / v.max_rms_error]
    if v.max_saturation > 0 and limit is not None:
        left.append(1.0 - sat / v.max_saturation)
    if limit is not None and job.constraints is not None:
        left.append(1.0 - result.peak_torque / limit)
    if speed is not None:
        left.append(1.0 - wheels / speed)
    m = np.min(np.stack(left), axis=0)
    return np.where(result.diverged | ~np.isfinite(m), -np.inf, m)


def max_speed(job: TuningJob) -> float | None:
    """The motors' wheel-speed limit, rad/s (None: not given)."""
    return job.settings.get("motors", {}).get("max_speed")


def _check(name: str, result: SimResult, job: TuningJob, note: str = "") -> Check:
    v, limit, speed = job.verdict, job.max_torque, max_speed(job)
    rms, sat = result.rms_position_error, saturation(result, limit)
    wheels = wheel_speed(result)
    ok = ~result.diverged & (rms <= v.max_rms_error) & (sat <= v.max_saturation)
    if limit is not None:
        ok &= result.peak_torque <= limit * (1 + 1e-9)
    if speed is not None:
        ok &= wheels <= speed
    return Check(
        name=name,
        runs=len(result),
        passed=int(ok.sum()),
        diverged=int(result.diverged.sum()),
        worst_rms=float(rms.max()),
        worst_peak_torque=float(result.peak_torque.max()),
        worst_saturation=float(sat.max()),
        worst_wheel_speed=float(wheels.max()) if speed is not None else 0.0,
        margin=float(_margins(job, result, rms, sat, wheels).min()),
        note=note,
    )


def _seeds(problem: TuningProblem, n: int, seed: int):
    return [seed] * n if problem.plant.noisy else None


def perturbed_plants(job: TuningJob, rng: np.random.Generator) -> list[PlantOptions]:
    """The verdict's perturbed robots: the job's plant with mass, inertia and friction factors drawn uniformly."""
    v, plant = job.verdict, job.problem.plant
    n = v.perturbed
    factors = rng.uniform(-1.0, 1.0, (n, 3)) * np.array([v.mass, v.inertia, v.friction]) + 1.0
    return [
        replace(plant, mass_factor=float(m), inertia_factor=float(i), friction_factor=float(f)) for m, i, f in factors
    ]


def judge(job: TuningJob, params: np.ndarray, *, mujoco: bool | None = None) -> Verdict:
    """The checks of a parameter vector on a job (module docstring).

    Parameters
    ----------
    job : TuningJob
        What :func:`wmr_gym.load_job` returns (or any object with its ``problem``, ``verdict``, ``seed``,
        ``max_torque``, ``constraints`` and ``settings``).
    params : array (k,)
        The controller's parameters.
    mujoco : bool, optional
        Run the MuJoCo check (None: when installed, asked for, and the problem's plant is not MuJoCo already).

    Returns
    -------
    Verdict
        ``.ok``, ``.checks``, ``.lines()``, ``.margin``, and the recorded one-robot ``.runs``.

    Examples
    --------
    >>> from wmr_gym import load_job
    >>> job = load_job("examples/robot.yaml")
    >>> judge(job, job.problem.controller.default, mujoco=False).checks[0].name
    'nominal'
    """
    problem = job.problem
    x = np.asarray(params, dtype=float)[None, :]
    runs = {"nominal": problem.evaluate(x, seeds=_seeds(problem, 1, job.seed), record=True)}
    checks = [_check("nominal", runs["nominal"], job)]
    skipped = []
    if mujoco is None:
        mujoco = job.verdict.mujoco and problem.plant.model != "mujoco" and _have_mujoco()
        if job.verdict.mujoco and problem.plant.model != "mujoco" and not mujoco:
            skipped.append("mujoco     SKIPPED (install the mujoco extra: pip install -e '.[mujoco]')")
    if mujoco:
        plant = replace(problem.plant, model="mujoco", model_params={"wheel_inertia": _wheel_inertia(problem)})
        runs["mujoco"] = problem.run(problem.build(x), plant=plant, seeds=_seeds(problem, 1, job.seed), record=True)
        checks.append(_check("mujoco", runs["mujoco"], job))
    n = job.verdict.perturbed
    if n:
        rng = np.random.default_rng([job.seed, 1])  # the verdict's own stream, apart from the tuner's
        plants = perturbed_plants(job, rng)
        batch = problem.build(np.repeat(x, n, axis=0))
        result = problem.run(batch, plant=plants, seeds=_seeds(problem, n, job.seed), record=True)
        v = job.verdict
        note = f"mass +-{v.mass:.0%}, inertia +-{v.inertia:.0%}, friction +-{v.friction:.0%}"
        checks.append(_check("perturbed", result, job, note))
    return Verdict(tuple(checks), tuple(skipped), runs)


def _wheel_inertia(problem: TuningProblem) -> float:
    params = problem.plant.model_params
    return float(getattr(params, "wheel_inertia", 2.5e-4))


def _have_mujoco() -> bool:
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True
