"""Tune your own robot: ``python -m tuners.tune FILE [--out DIR]`` (also ``wmrtrack tune``).

One problem file (:mod:`wmr_gym.problem_file`) in: the robot, its motors, its path, the
controller and the tuner. Gains that a robot's own stack reads out, with a verdict on
whether they will hold (:mod:`tuners.analysis.verdict`) and, when no gains meet the motors'
limits, the reason and the remedies measured on this robot. :func:`tune` is the library
function; the command line is a thin layer over it. Bad input (a misspelt key, a path that
cannot be read or followed, an unknown tuner) prints one line and exits 2, before any work,
with no output file.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from tuners.contract.registry import make_tuner, resolve_tuner
from tuners.contract.serial import jsonable
from tuners.experiments.tune_remedies import Candidate, bound_warnings, choose, job_objective, remedies, retarget
from tuners.harness.cli import HelpFormatter, out_problem
from tuners.harness.outdir import FolderBusy, FolderNotEmpty, OutputFolder
from tuners.harness.provenance import provenance
from wmr_gym import Objective, SimResult, controller_spec, load_job
from wmr_gym.atomic import atomic_write
from wmr_gym.jit import announce_compile
from wmr_gym.problem_file import AUTO_CANDIDATES, MAX_BUDGET, TuningJob
from wmr_gym.ros.nav2 import DISTROS
from wmr_gym.runtime.verdict import Verdict, judge

__all__ = ["Interrupted", "TuneOutcome", "tune", "diagnose", "load_checkpoint", "save_checkpoint", "parse_args", "main"]


@dataclass(frozen=True)
class TuneOutcome:
    """What :func:`tune` found: the best parameters, their recorded run, the default gains' run, the verdict."""

    job: TuningJob
    best_params: np.ndarray
    best_run: SimResult
    default_run: SimResult | None
    lqr_gain: np.ndarray | None
    history: np.ndarray
    evaluations: int
    wall_time: float
    verdict: Verdict
    diagnosis: tuple[str, ...]
    revision: str | None
    warnings: tuple[str, ...] = ()
    remedies: tuple[str, ...] = ()
    choice: tuple[str, ...] = ()


def _lqr_gain(job: TuningJob, params: np.ndarray) -> np.ndarray | None:
    ctrl = job.problem.build(params[None, :])
    k = getattr(getattr(ctrl, "dynamic", None), "k", None)
    return None if k is None else np.asarray(k[0])


def _peak_time(run: SimResult) -> float:
    tau = np.abs(run.traces.torques[0]).max(axis=1)
    return float(run.traces.t[int(np.argmax(tau))])


def diagnose(job: TuningJob, params: np.ndarray, run: SimResult) -> tuple[str, ...]:
    """Why the best gains break the motors' limit, and what works instead, measured on this robot (empty when
    they meet it). Only a constrained job can break it: saturating motors never exceed their limit."""
    limit = job.max_torque
    if limit is None or job.constraints is None or run.peak_torque[0] <= limit:
        return ()
    lines = [
        f"no gains the tuner tried keep the commanded torque within the motors' {limit:g} N m: the best asks "
        f"{run.peak_torque[0]:.3g} N m at t = {_peak_time(run):.2f} s"
    ]
    demand = getattr(job.problem.task, "motor_demand", None)
    if demand is not None:
        need, at = demand(job.problem.robot, getattr(job.problem.plant.model_params, "wheel_inertia", 0.0))
        lines.append(f"the path itself asks {need:.3g} N m at t = {at:.2f} s (its accelerations, with no error)")
    else:
        lines.append("the reference starts at speed from rest, so the feed-forward asks a start-up jump at t = 0")
    saturated = replace(job.problem, plant=replace(job.problem.plant, torque_limit=limit))
    sat = saturated.evaluate(params[None, :], seeds=[job.seed] if saturated.plant.noisy else None)
    lines.append(
        f"remedy, measured: motors.handling: saturate (motors that clip at {limit:g} N m) gives these gains an RMS "
        f"error of {100 * sat.rms_position_error[0]:.2f} cm{' but diverges' if sat.diverged[0] else ''}"
    )
    bsc = controller_spec("bsc_fopid")
    alt = replace(job.problem, controller=bsc, bounds=None)
    alt_run = alt.evaluate(np.asarray(bsc.default)[None, :], seeds=[job.seed] if alt.plant.noisy else None)
    lines.append(
        f"remedy, measured: controller: bsc_fopid at its default gains asks {alt_run.peak_torque[0]:.3g} N m "
        f"(RMS error {100 * alt_run.rms_position_error[0]:.2f} cm)"
    )
    return tuple(lines)


def _progress_bar(total: int, enabled: bool):
    if not enabled:
        return None, lambda n: None
    from tqdm.auto import tqdm

    bar = tqdm(total=total, desc="tuning", unit="ep", file=sys.stderr, dynamic_ncols=True)
    return bar, bar.update


def _warm_up(job: TuningJob, stream) -> None:
    """Compile the kernels of this controller and plant before the progress bar starts, saying so."""
    if announce_compile(stream):
        t0 = time.perf_counter()
        Objective(job.problem, seed=job.seed)(np.asarray(job.problem.controller.default, dtype=float)[None, :])
        print(f"compiled in {time.perf_counter() - t0:.0f} s", file=stream, flush=True)


#: Seconds between two checkpoints of a running tune (a SIGKILL loses at most the evaluations since the last).
CHECKPOINT_SECONDS = 2.0
#: The checkpoint's format and version.
CHECKPOINT_FORMAT = "wmrtrack-tune-checkpoint/1"


class Interrupted(Exception):
    """A tune stopped by Ctrl-C (SIGINT), its checkpoint saved: ``evaluations`` told, in ``checkpoint``."""

    def __init__(self, evaluations: int, checkpoint: Path | None) -> None:
        super().__init__(f"interrupted after {evaluations} evaluations")
        self.evaluations, self.checkpoint = evaluations, checkpoint


def _job_key(job: TuningJob) -> dict:
    """What a checkpoint must match to be resumed: the problem file's content, the tuner, its budget and seed."""
    return {
        "settings": jsonable(job.settings),
        "path_sha256": job.path_sha256,
        "tuner": job.tuner,
        "budget": job.budget,
        "seed": job.seed,
    }


def _objective_state(objective) -> dict | None:
    return objective.state_dict() if hasattr(objective, "state_dict") else None


def save_checkpoint(path: Path, job: TuningJob, tuner, objective_states: dict[int, dict | None]) -> Path:
    """The running tune's checkpoint: the tuner's state, the best so far, and the objective's state (its noise
    generator) as it was when the told evaluations were done (``objective_states``: by count of evaluations)."""
    state = tuner.state_dict()
    told = [(np.asarray(b["x"], dtype=float), np.asarray(b["cost"], dtype=float)) for b in state["told"]]
    best = None
    if told:
        x = np.concatenate([b[0] for b in told])
        c = np.concatenate([b[1] for b in told])
        c = np.where(np.isfinite(c), c, np.inf)
        i = int(np.argmin(c))
        names = job.problem.controller.param_names
        best = {"cost": float(c[i]), "parameters": dict(zip(names, map(float, x[i]), strict=True))}
    doc = {
        "format": CHECKPOINT_FORMAT,
        "job": _job_key(job),
        "evaluations": state["evaluations"],
        "best_so_far": best,
        "objective": objective_states.get(state["evaluations"]),
        "tuner": state,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, json.dumps(doc))


def load_checkpoint(path: Path, job: TuningJob) -> dict:
    """The checkpoint at ``path`` for ``job``; ValueError naming the file if it is missing, torn or another job's."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"--resume: no checkpoint at {path}; run without --resume to start afresh") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(
            f"--resume: the checkpoint {path} is unreadable or torn ({exc}); delete it to start afresh"
        ) from None
    if not isinstance(doc, dict) or doc.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"--resume: {path} is not a checkpoint of this version ({CHECKPOINT_FORMAT}); delete it")
    if doc.get("job") != json.loads(json.dumps(_job_key(job))):
        raise ValueError(
            f"--resume: the checkpoint {path} is of another problem, tuner, budget or seed than this run; "
            "run with the same file and flags, or delete it"
        )
    return doc


class _Eta:
    """Prints once, after the first few seconds of evaluations, how long the whole budget will take."""

    AFTER_SECONDS = 3.0

    def __init__(self, start: int, budget: int) -> None:
        self.start, self.budget, self.t0, self.said = start, budget, time.monotonic(), False

    def update(self, told: int) -> None:
        elapsed = time.monotonic() - self.t0
        if self.said or elapsed < self.AFTER_SECONDS or told <= self.start:
            return
        self.said = True
        rate = (told - self.start) / elapsed
        left = (self.budget - told) / rate
        print(f"{told - self.start} evaluations in {elapsed:.0f} s: about {left / 60:.1f} min left", file=sys.stderr)


def _drive(job: TuningJob, tuner, objective, tick, checkpoint: Path | None, resume: dict | None, every: float):
    """Ask and tell to the budget, checkpointing every ``every`` seconds; the tuner's result."""
    if resume is not None:
        if resume.get("objective") is not None:
            objective.load_state_dict(resume["objective"])
        tuner.load_state_dict(resume["tuner"], objective=objective, progress=tick)
    else:
        tuner.start(objective.bounds, job.budget, progress=tick, objective=objective)
    last = time.monotonic()
    told = tuner.state_dict()["evaluations"]
    eta = _Eta(told, job.budget)
    # the objective's state at each count of evaluations told: a Ctrl-C between evaluating a batch and telling it
    # saves the state from before the batch, which the resumed run evaluates again with the same noise
    states = {told: _objective_state(objective)}
    try:
        while not tuner.done:
            x = tuner.ask()
            costs = np.asarray(objective(x), dtype=float)
            states = {told: states[told], told + len(x): _objective_state(objective)}
            tuner.tell(x, costs)
            told += len(x)
            eta.update(told)
            if checkpoint is not None and time.monotonic() - last >= every:
                save_checkpoint(checkpoint, job, tuner, states)
                last = time.monotonic()
        return tuner.result()
    except KeyboardInterrupt:
        if checkpoint is None:
            raise Interrupted(tuner.state_dict()["evaluations"], None) from None
        save_checkpoint(checkpoint, job, tuner, states)
        raise Interrupted(tuner.state_dict()["evaluations"], checkpoint) from None
    finally:
        tuner.close()


def tune(
    job: TuningJob,
    *,
    progress: bool = True,
    tuner_options: dict | None = None,
    stream=None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    checkpoint_every: float = CHECKPOINT_SECONDS,
    remedy: bool = True,
    remedy_others: bool = True,
) -> TuneOutcome:
    """Run the job's tuner within its budget, then judge the best gains (module docstring).

    Parameters
    ----------
    job : TuningJob
        The robot, path, plant, controller, tuner, budget, seed and verdict ranges (:func:`wmr_gym.load_job`).
    progress : bool
        Show a progress bar of the evaluations.
    tuner_options : dict, optional
        Options of the job's tuner (:func:`~tuners.make_tuner`).
    stream : file, optional
        Where messages go (standard error if None).
    checkpoint : str or Path, optional
        A file the run's state is saved to every ``checkpoint_every`` seconds (0: every batch) and on Ctrl-C.
    resume : bool
        Go on from ``checkpoint``: the resumed run ends where the uninterrupted one ends.
    checkpoint_every : float
    remedy, remedy_others : bool
        Measure remedies when the verdict is NOT READY (a slower path; the other candidates, tuned briefly).

    Returns
    -------
    TuneOutcome
        The best parameters, their recorded run, the default gains' run, the history and the verdict.

    Raises
    ------
    Interrupted
        On Ctrl-C (SIGINT), after the checkpoint is saved.
    ValueError
        With ``resume``, for a missing checkpoint, or one of another job or format version.
    """
    stream = stream or sys.stderr
    checkpoint = None if checkpoint is None else Path(checkpoint)
    state = load_checkpoint(checkpoint, job) if resume and checkpoint is not None else None
    _warm_up(job, stream)
    objective = job_objective(job)
    tuner = make_tuner(job.tuner, seed=job.seed, **(tuner_options or {}))
    bar, tick = _progress_bar(job.budget, progress)
    t0 = time.perf_counter()
    try:
        result = _drive(job, tuner, objective, tick, checkpoint, state, checkpoint_every)
    finally:
        if bar is not None:
            bar.close()
    return _outcome(job, result, time.perf_counter() - t0, remedy, remedy_others)


def _outcome(job: TuningJob, result, wall: float, remedy: bool, remedy_others: bool) -> TuneOutcome:
    """The tuned gains' recorded run beside the default gains', judged, diagnosed and (if asked) remedied."""
    best = np.asarray(result.best_x, dtype=float)
    seeds = [job.seed] if job.problem.plant.noisy else None
    best_run = job.problem.evaluate(best[None, :], seeds=seeds, record=True)
    default = np.asarray(job.problem.controller.default, dtype=float)
    default_run = job.problem.evaluate(default[None, :], seeds=seeds, record=True)
    verdict = judge(job, best)
    return TuneOutcome(
        job=job,
        best_params=best,
        best_run=best_run,
        default_run=default_run,
        lqr_gain=_lqr_gain(job, best),
        history=np.asarray(result.history, dtype=float),
        evaluations=int(result.evaluations),
        wall_time=wall,
        verdict=verdict,
        diagnosis=diagnose(job, best, best_run),
        revision=provenance()["git_revision"] or provenance()["packages"]["wmrtrack"],
        warnings=tuple(bound_warnings(job, best)),
        remedies=remedies(job, best, verdict, others=remedy_others) if remedy else (),
    )


def tune_auto(job: TuningJob, *, progress: bool = True, stream=None) -> TuneOutcome:
    """``controller: auto``: tune each of :data:`~wmr_gym.problem_file.AUTO_CANDIDATES` with an equal share of the
    budget, keep the one that passes with the best margin (:func:`~tuners.experiments.tune_remedies.choose`), and
    say why. No checkpoint is kept (a Ctrl-C ends it with nothing written)."""
    share = max(1, job.budget // len(AUTO_CANDIDATES))
    outcomes, candidates = {}, []
    for name in AUTO_CANDIDATES:
        outcome = tune(replace(retarget(job, name), budget=share), progress=progress, stream=stream, remedy=False)
        outcomes[name] = outcome
        candidates.append(Candidate(name, outcome.best_params, float(outcome.best_run.cost[0]), outcome.verdict))
    chosen, lines = choose(candidates)
    best = outcomes[chosen.controller]
    lines.insert(0, f"controller: auto tuned {len(AUTO_CANDIDATES)} controllers, {share} evaluations each")
    extra = remedies(best.job, best.best_params, best.verdict, others=False)
    return replace(best, choice=tuple(lines), remedies=extra)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m tuners.tune", description=__doc__.split("\n\n")[0], formatter_class=HelpFormatter
    )
    p.add_argument("file", help="the problem file (YAML): robot, motors, path, controller, tuner")
    p.add_argument("--out", default="runs/tune", help="folder for gains.yaml, the ROS 2 file and report.md")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out whole (refused without it)")
    p.add_argument("--resume", action="store_true", help="go on from the checkpoint an interrupted run left")
    p.add_argument(
        "--allow-outside-paths", action="store_true", help="let the problem file name files outside its folder"
    )
    p.add_argument(
        "--checkpoint-every",
        type=float,
        default=CHECKPOINT_SECONDS,
        metavar="S",
        help="seconds between checkpoints (0: after every batch); a SIGKILL loses at most this much work",
    )
    p.add_argument(
        "--nav2-distro",
        choices=DISTROS,
        default="jazzy",
        help="the Nav2 distro of <node>.nav2.yaml (rpp_nav2, mppi): humble and jazzy read desired_linear_vel, "
        "rolling max_linear_vel",
    )
    p.add_argument("--tuner", default=None, help="override the file's tuner")
    p.add_argument("--budget", type=int, default=None, help="override the file's budget (episodes)")
    p.add_argument("--seed", type=int, default=None, help="override the file's seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _job_of(parser: argparse.ArgumentParser, args: argparse.Namespace) -> TuningJob:
    try:
        job = load_job(args.file, allow_outside_paths=args.allow_outside_paths)
    except ValueError as exc:
        parser.exit(2, f"error: {exc}\n")
    changes = {k: getattr(args, k) for k in ("tuner", "budget", "seed") if getattr(args, k) is not None}
    if not args.checkpoint_every >= 0:
        parser.exit(2, "error: --checkpoint-every must be a number of seconds >= 0\n")
    if not 1 <= changes.get("budget", 1) <= MAX_BUDGET or changes.get("seed", 0) < 0:
        parser.exit(2, f"error: --budget must be within 1 and {MAX_BUDGET:,}, and --seed >= 0\n")
    job = replace(job, **changes)
    try:
        job = replace(job, tuner=resolve_tuner(job.tuner))
        make_tuner(job.tuner, seed=job.seed)  # a tuner whose extra is missing says so here, before any work
    except (ValueError, ImportError) as exc:
        parser.exit(2, f"error: {args.file}: tuner: {exc}\n")
    problem = out_problem(args.out)
    if problem:
        parser.exit(2, f"error: --out {args.out!r}: {problem}\n")
    return job


def parse_args(argv=None) -> tuple[argparse.Namespace, TuningJob]:
    """The flags and the job they ask for; bad input exits 2 with one line, before any work."""
    parser = build_parser()
    args = parser.parse_args(argv)
    return args, _job_of(parser, args)


def _announce(job: TuningJob) -> None:
    spec = job.problem.controller
    robots = f", {job.robust_scenarios} robots per evaluation" if job.robust_scenarios else ""
    what = f"controller: auto ({', '.join(AUTO_CANDIDATES)})" if job.auto else f"{spec.name} ({spec.dim} parameters)"
    print(
        f"tuning {what} on the {job.problem.plant.model} plant, a path of "
        f"{job.problem.task.duration:.1f} s, with {job.tuner} for {job.budget} evaluations{robots}",
        flush=True,
    )
    for line in job.warnings:
        print(f"warning: {line}", flush=True)


def _summarise(outcome: TuneOutcome) -> None:
    job, s, spec = outcome.job, outcome.best_run, outcome.job.problem.controller
    episodes = outcome.evaluations * max(job.robust_scenarios, 1)
    print(
        f"tuned in {outcome.wall_time:.1f} s ({outcome.evaluations} evaluations, {episodes} episodes): cost "
        f"{s.cost[0]:.6g}, RMS position error {100 * s.rms_position_error[0]:.2f} cm, peak torque "
        f"{s.peak_torque[0]:.3g} N m on the nominal robot"
    )
    print("gains: " + ", ".join(f"{n}={v:.6g}" for n, v in zip(spec.param_names, outcome.best_params, strict=True)))
    for line in outcome.choice:
        print(f"auto: {line}")
    for line in outcome.warnings:
        print(f"warning: {line}")
    for line in outcome.diagnosis:
        print(f"feasibility: {line}")
    for line in outcome.verdict.lines():
        print(line)
    for line in outcome.remedies:
        print(f"  {line}")


def run(args: argparse.Namespace, job: TuningJob) -> int:
    """Tune into ``args.out`` through an :class:`~tuners.harness.outdir.OutputFolder`; the exit code."""
    from tuners.reporting.tune import write_outputs

    try:
        folder = OutputFolder(args.out, force=args.force).__enter__()
    except (FolderBusy, FolderNotEmpty, ValueError) as exc:
        print(f"error: --out {args.out!r}: {exc}", file=sys.stderr)
        return 2
    try:
        _announce(job)
        checkpoint = folder.partial / "checkpoint.json"
        if job.auto and args.resume:
            print("error: --resume: controller: auto keeps no checkpoint; run it again", file=sys.stderr)
            return 2
        try:
            if job.auto:
                outcome = tune_auto(job, progress=not args.no_progress)
            else:
                outcome = tune(
                    job,
                    progress=not args.no_progress,
                    checkpoint=checkpoint,
                    resume=args.resume,
                    checkpoint_every=args.checkpoint_every,
                )
        except Interrupted as stop:
            kept = (
                f"checkpoint {stop.checkpoint}; go on with --resume (the same file and flags)"
                if stop.checkpoint is not None
                else "nothing was written"
            )
            print(f"interrupted after {stop.evaluations} evaluations; {kept}", file=sys.stderr)
            return 130
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        _summarise(outcome)
        files = write_outputs(outcome, folder.staging, nav2_distro=args.nav2_distro)
        folder.commit()
        print(f"wrote {', '.join(f.name for f in files)} to {args.out}/")
        return 0
    except OSError as exc:
        print(f"error: writing {args.out}: {exc.strerror or exc}; the folder is as it was", file=sys.stderr)
        return 1
    finally:
        folder.__exit__(None, None, None)


def main(argv=None) -> int:
    try:
        args, job = parse_args(argv)
        return run(args, job)
    except KeyboardInterrupt:  # before or after the tuner's loop (which checkpoints): one line, nothing written
        print("interrupted; nothing was written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
