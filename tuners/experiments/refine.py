"""Refine tuned gains on the robot in tens of trials: ``wmrtrack refine init|ask|tell|best|status``.

Each step is one command, so a person runs the robot in between::

    wmrtrack refine init GAINS --state STATE [--budget 20] [--problem FILE] [--method sim_residual]
    wmrtrack refine ask STATE --out TRIAL.yaml      # the next gains to try: a gains file the tracker loads
    wmrtrack refine tell STATE TRIAL.yaml RUN       # RUN: a rosbag2 or a CSV t,x,y,theta of that trial
    wmrtrack refine tell STATE TRIAL.yaml --cost C  # or a cost you measured yourself (--unsafe if it was)
    wmrtrack refine best STATE --out GAINS.yaml     # the best gains measured on the robot so far
    wmrtrack refine status STATE                    # trials, costs, the model's belief, what is left

STATE is one JSON file (format :data:`STATE_FORMAT`), written atomically: an interrupted ``ask`` or ``tell``
leaves it as it was, and a state of another version or a corrupt one is refused and never rewritten. The
proposals come from :mod:`tuners.experiments.refine_methods` (``reident`` by default: the measured winner
of ``tuners.refine_bench``, ``docs/results/refine/``). Every proposal of the simulation-informed methods passes
the simulation's verdict (:func:`wmr_gym.runtime.verdict.judge`) on the file's robot and perturbed robots
first. A trial is unsafe when the robot reports it (``--unsafe``), when its run leaves the reference by more
than the simulator's divergence bound, or when its recorded efforts sit at the torque limit longer than the
verdict allows; an unsafe trial halves the trust region and never becomes the best.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

from tuners.experiments.refine_methods import METHODS, Context, Trial, propose, trust_radius
from wmr_gym.atomic import atomic_write
from wmr_gym.problem_file import VerdictSettings
from wmr_gym.runtime.gains_file import gains_document, problem_of, read_gains

__all__ = ["DEFAULT_METHOD", "STATE_FORMAT", "RefineJob", "context_of", "init", "ask", "tell", "best", "main"]

STATE_FORMAT = "wmrtrack-refine/1"
DEFAULT_METHOD = "reident"


@dataclass(frozen=True)
class RefineJob:
    """What the verdict needs of a job (:class:`wmr_gym.problem_file.TuningJob`'s fields it reads)."""

    problem: object
    verdict: VerdictSettings = field(default_factory=VerdictSettings)
    seed: int = 0
    max_torque: float | None = None
    constraints: dict | None = None
    settings: dict = field(default_factory=dict)


def job_of(gains_path: str | Path, problem_path: str | Path | None = None) -> RefineJob:
    """The job of a gains file: its own problem, and the verdict of ``problem_path`` (default: the defaults)."""
    gains = read_gains(gains_path)
    problem = problem_of(gains)
    limit = problem.plant.torque_limit
    if problem_path is None:
        return RefineJob(problem, max_torque=limit, settings={"motors": gains.doc.get("limits", {})})
    from wmr_gym import load_job

    job = load_job(problem_path)
    return RefineJob(problem, job.verdict, job.seed, job.max_torque, job.constraints, job.settings)


def context_of(job: RefineJob, x_sim: np.ndarray, candidates: int = 512) -> Context:
    """The methods' :class:`~tuners.experiments.refine_methods.Context` on ``job``'s robot (its simulation)."""
    from wmr_gym.runtime.verdict import judge

    problem = job.problem
    spec = problem.controller
    bounds = np.array(problem.bounds if problem.bounds is not None else spec.bounds, dtype=float)

    def sim_cost(x):
        return problem.evaluate(np.atleast_2d(x)).cost

    def safe(x):
        return np.array([judge(job, row, mujoco=False).ok for row in np.atleast_2d(x)])

    return Context(bounds, np.asarray(x_sim, dtype=float), sim_cost, safe, *_model_hooks(job), candidates)


def _model_hooks(job: RefineJob):
    """``simulate`` and ``retune`` of the context: the file's robot with other factors and a delay."""
    from wmr_gym.controllers.delay import ActuationDelay

    problem = job.problem
    base = float(getattr(problem.plant.model_params, "wheel_inertia", 2.5e-4) or 2.5e-4)

    def plant(f):
        return replace(problem.plant, mass_factor=float(f[0]), friction_factor=float(f[1]),
                       model_params={"wheel_inertia": base * float(f[2])})  # fmt: skip

    def run(x, f, delay, record=False):
        return problem.run(ActuationDelay(problem.build(np.atleast_2d(x)), int(delay)), plant=plant(f), record=record)

    def simulate(x, factors, delay):
        """Poses (m, n, T, 3) of gains x (n, k) on each of the m robots ``factors`` (m, 3), a batch for each wheel
        inertia (a batch runs one plant model)."""
        x, factors = np.atleast_2d(x), np.atleast_2d(factors)
        out = [None] * len(factors)
        for w in np.unique(factors[:, 2]):
            idx = np.flatnonzero(factors[:, 2] == w)
            plants = [plant(factors[i]) for i in idx for _ in range(len(x))]
            ctrl = ActuationDelay(problem.build(np.tile(x, (len(idx), 1))), int(delay))
            pose = problem.run(ctrl, plant=plants, record=True).traces.pose
            for j, i in enumerate(idx):
                out[i] = pose[j * len(x) : (j + 1) * len(x)]
        return np.stack(out)

    def retune(x0, f, delay, evals, seed):
        import cma

        box = problem.bounds if problem.bounds is not None else problem.controller.bounds
        lo, hi = np.array(box, dtype=float).T
        es = cma.CMAEvolutionStrategy((x0 - lo) / (hi - lo), 0.05,
                                      {"seed": seed + 1, "popsize": 8, "bounds": [0, 1], "verbose": -9})  # fmt: skip
        for _ in range(max(1, evals // 8)):
            u = np.asarray(es.ask())
            es.tell(list(u), np.log(np.maximum(run(lo + u * (hi - lo), f, delay).cost, 1e-300)).tolist())
        x = lo + np.clip(es.result.xbest, 0, 1) * (hi - lo)
        from wmr_gym.runtime.verdict import judge

        on_model = run(x, f, delay)
        return x, bool(judge(job, x, mujoco=False).ok and not on_model.diverged[0])

    return simulate, retune


# ----------------------------------------------------------------------------------------------- the state


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _load(path: str | Path) -> dict:
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        start = f"`wmrtrack refine init GAINS --state {path}`"
        raise ValueError(f"{path}: no refinement state; start one with {start}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: the refinement state is unreadable or corrupt ({exc}); not rewritten") from None
    if not isinstance(doc, dict) or doc.get("format") != STATE_FORMAT:
        raise ValueError(f"{path}: not a refinement state of this version ({STATE_FORMAT}); it was not rewritten")
    return doc


def _save(path: str | Path, doc: dict) -> None:
    atomic_write(Path(path), json.dumps(doc))


def _trials(doc: dict) -> list[Trial]:
    return [Trial(np.array(t["x"]), float(t["cost"]), bool(t["unsafe"]),
                  None if t.get("poses") is None else np.array(t["poses"]))
            for t in doc["trials"] if t["status"] == "told"]  # fmt: skip


def init(gains: str | Path, state: str | Path, *, budget: int = 20, method: str = DEFAULT_METHOD,
         seed: int = 0, problem: str | Path | None = None) -> dict:  # fmt: skip
    """Start a refinement of ``gains`` (module docstring) into a new ``state`` file; refuses to overwrite one."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if not 1 <= budget <= 1000:
        raise ValueError(f"--budget must be within 1 and 1000 trials, got {budget}")
    if Path(state).exists():
        raise ValueError(f"{state} exists: a refinement is under way there (delete it to start again)")
    gains, job = Path(gains).resolve(), job_of(gains, problem)
    doc = {
        "format": STATE_FORMAT,
        "gains_file": str(gains),
        "gains_sha256": _sha(gains),
        "problem_file": None if problem is None else str(Path(problem).resolve()),
        "method": method,
        "seed": int(seed),
        "budget": int(budget),
        "names": list(job.problem.controller.param_names),
        "x_sim": read_gains(gains).params.tolist(),
        "trials": [],
    }
    _save(state, doc)
    return doc


def _job_of_state(doc: dict) -> RefineJob:
    gains = Path(doc["gains_file"])
    if not gains.exists() or _sha(gains) != doc["gains_sha256"]:
        raise ValueError(f"{gains}: the gains file the refinement started from is gone or changed")
    return job_of(gains, doc["problem_file"])


def _trial_file(doc: dict, job: RefineJob, trial: dict, out: Path) -> None:
    text = gains_document(job.problem, np.array(trial["x"]))
    text["trial"] = {"id": trial["id"], "method": doc["method"]}
    atomic_write(out, yaml.safe_dump(text, sort_keys=False))


def ask(state: str | Path, out: str | Path) -> dict:
    """Propose the next trial into the gains file ``out``; the trial (module docstring)."""
    doc = _load(state)
    told = [t for t in doc["trials"] if t["status"] == "told"]
    if len(told) >= doc["budget"]:
        raise ValueError(f"the budget of {doc['budget']} trials is spent; `wmrtrack refine best {state} --out "
                         "GAINS.yaml` writes the best gains measured")  # fmt: skip
    job = _job_of_state(doc)
    pending = [t for t in doc["trials"] if t["status"] == "asked"]
    if pending:
        _trial_file(doc, job, pending[0], Path(out))
        return pending[0]
    ctx = context_of(job, np.array(doc["x_sim"]))
    x = propose(doc["method"], ctx, _trials(doc), doc["seed"])
    trial = {"id": len(doc["trials"]) + 1, "x": x.tolist(), "status": "asked", "cost": None, "unsafe": False}
    _trial_file(doc, job, trial, Path(out))
    doc["trials"].append(trial)
    _save(state, doc)
    return trial


def _measure(job: RefineJob, trial_file: Path, run: Path) -> tuple[float, bool, list]:
    """(cost, unsafe, poses at the reference's samples) of a recorded run of the trial."""
    from wmr_gym.runtime.score import read_run, resample_poses, score_run
    from wmr_gym.simulator import sample_times

    s = score_run(run, trial_file)
    rec = read_run(run)
    problem = job.problem
    start_pose = np.asarray(problem.task.start_pose, dtype=float)
    if np.hypot(*(rec.poses[0, :2] - start_pose[:2])) > max(0.5, 10 * job.verdict.max_rms_error):
        raise ValueError(f"{run}: the run starts {np.hypot(*(rec.poses[0, :2] - start_pose[:2])):.2f} m from the "
                         "trial's reference: a run of another path")  # fmt: skip
    unsafe = s.rms_position_error_m > problem.sim.max_position_error
    if rec.efforts is not None and job.max_torque is not None:
        unsafe |= float(np.mean(np.abs(rec.efforts).max(axis=1) >= 0.99 * job.max_torque)) > job.verdict.max_saturation
    times = s.start_s + sample_times(float(problem.task.duration), float(problem.sim.dt))
    poses = resample_poses(rec.stamps, rec.poses, times)
    return s.cost, bool(unsafe), np.round(poses, 6).tolist()


def tell(state: str | Path, trial_file: str | Path, run: str | Path | None = None, *, cost: float | None = None,
         unsafe: bool = False) -> dict:  # fmt: skip
    """Record the run (or the measured ``cost``) of an asked trial; refuses one never asked or told already."""
    doc = _load(state)
    trial_file = Path(trial_file)
    meta = (yaml.safe_load(trial_file.read_text(encoding="utf-8")) or {}).get("trial") or {}
    match = [t for t in doc["trials"] if t["id"] == meta.get("id")]
    if not match:
        raise ValueError(f"{trial_file}: trial {meta.get('id')!r} was never asked by {state}")
    trial = match[0]
    if trial["status"] == "told":
        raise ValueError(f"trial {trial['id']} was told already (cost {trial['cost']:.6g})")
    if not np.allclose(read_gains(trial_file).params, trial["x"], rtol=0, atol=1e-12):
        raise ValueError(f"{trial_file}: its gains are not trial {trial['id']}'s (edited?); ask again for the trial")
    if (run is None) == (cost is None):
        raise ValueError("tell needs a RUN or --cost C, not both")
    if cost is not None:
        if not np.isfinite(cost) or cost < 0:
            raise ValueError(f"--cost must be a finite number >= 0, got {cost!r}")
        measured, bad, poses = float(cost), False, None
    else:
        measured, bad, poses = _measure(_job_of_state(doc), trial_file, Path(run))
    trial.update(status="told", cost=measured, unsafe=bool(unsafe or bad), poses=poses)
    _save(state, doc)
    return trial


def best(state: str | Path, out: str | Path) -> dict:
    """Write the best safe trial's gains (measured on the robot) as a gains file; that trial."""
    doc = _load(state)
    told = [t for t in doc["trials"] if t["status"] == "told" and not t["unsafe"]]
    if not told:
        raise ValueError("no safe trial is told yet: ask, run and tell one first")
    top = min(told, key=lambda t: t["cost"])
    _trial_file(doc, _job_of_state(doc), top, Path(out))
    return top


def status(state: str | Path) -> list[str]:
    """Lines that say the trials, their costs, the best, the model's belief and what is left."""
    doc = _load(state)
    told = [t for t in doc["trials"] if t["status"] == "told"]
    lines = [f"{doc['method']} refinement of {doc['gains_file']}: {len(told)} of {doc['budget']} trials told"]
    lines += [f"  trial {t['id']}: " + (f"cost {t['cost']:.6g}" + (" UNSAFE" if t["unsafe"] else "")
              if t["status"] == "told" else "asked, waiting for its run") for t in doc["trials"]]  # fmt: skip
    safe = [t for t in told if not t["unsafe"]]
    if safe:
        top = min(safe, key=lambda t: t["cost"])
        lines.append(f"best: trial {top['id']}, cost {top['cost']:.6g}")
    if doc["method"] == "sim_residual" and told:
        lines.append(f"trust region half side: {trust_radius(_trials(doc)):.3g} of the box")
    lines.append(f"unsafe trials: {sum(t['unsafe'] for t in told)}; left: {doc['budget'] - len(told)}")
    return lines


# --------------------------------------------------------------------------------------------------- the CLI


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wmrtrack refine", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="step", required=True)
    i = sub.add_parser("init", help="start a refinement from tuned gains")
    i.add_argument("gains")
    i.add_argument("--state", required=True)
    i.add_argument("--budget", type=int, default=20)
    i.add_argument("--method", default=DEFAULT_METHOD, choices=METHODS)
    i.add_argument("--seed", type=int, default=0)
    i.add_argument("--problem", default=None, help="the problem file (its verdict settings); default: defaults")
    a = sub.add_parser("ask", help="the next gains to try")
    a.add_argument("state")
    a.add_argument("--out", required=True)
    t = sub.add_parser("tell", help="the run of a trial")
    t.add_argument("state")
    t.add_argument("trial")
    t.add_argument("run", nargs="?")
    t.add_argument("--cost", type=float, default=None)
    t.add_argument("--unsafe", action="store_true", help="the robot was unsafe on this trial")
    b = sub.add_parser("best", help="the best gains measured so far")
    b.add_argument("state")
    b.add_argument("--out", required=True)
    s = sub.add_parser("status", help="trials, costs, what is left")
    s.add_argument("state")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.step == "init":
            init(args.gains, args.state, budget=args.budget, method=args.method, seed=args.seed, problem=args.problem)
            print(f"refinement of {args.gains} in {args.state}: {args.budget} trials, method {args.method}")
        elif args.step == "ask":
            trial = ask(args.state, args.out)
            print(f"trial {trial['id']}: run the robot with {args.out}, then `wmrtrack refine tell {args.state} "
                  f"{args.out} RUN`")  # fmt: skip
        elif args.step == "tell":
            trial = tell(args.state, args.trial, args.run, cost=args.cost, unsafe=args.unsafe)
            print(f"trial {trial['id']}: cost {trial['cost']:.6g}{' (unsafe)' if trial['unsafe'] else ''}")
        elif args.step == "best":
            top = best(args.state, args.out)
            print(f"best: trial {top['id']}, cost {top['cost']:.6g}, written to {args.out}")
        else:
            print("\n".join(status(args.state)))
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
