"""The files ``wmrtrack tune`` writes: the gains for the robot's own stack, and a report to read.

* ``gains.yaml``: format ``wmrtrack-gains/2`` (:mod:`wmr_gym.runtime.gains_file`): the controller, its
  parameters, its fixed settings, the robot model, the plant, the period, the reference and the conventions,
  which :func:`wmr_gym.runtime.load_tracker` rebuilds the controller from; then the LQR gain matrix
  ``lqr_gain`` (4 x 4, u = u_ff - K (x - x_ref) on [V, omega, omega_L, omega_R]) when the controller has one,
  the motors' limits, the path file and its SHA-256, the code's revision, and the tuned run's cost, RMS error
  and peaks.
* ``<node>.ros2.yaml``: the parameter file of the ROS 2 node ``wmrtrack_controller``
  (:class:`wmr_gym.ros.node_core.NodeParameters` under ``<node>: ros__parameters:``), naming ``gains.yaml``;
* ``<node>.nav2.yaml`` and ``<node>.base.yaml`` for a controller with a Nav2 counterpart (``rpp_nav2``,
  ``mppi``: :func:`wmr_gym.ros.nav2.nav2_files`), for the Nav2 distro asked for;
* ``bags/nominal/`` (and ``bags/mujoco/`` when the verdict ran MuJoCo): each verdict run as a rosbag2 in MCAP
  (:func:`wmr_gym.ros.bag.write_run`), for Foxglove, PlotJuggler or rviz2, and for ``wmrtrack score``; with the
  ``ros`` extra (rosbags) missing, report.md says they were skipped;
* ``report.md`` with ``tracking.png`` (path against reference), ``errors.png`` and ``torques.png``
  (against the limit), ``convergence.png`` and ``convergence.csv`` (best cost per evaluation).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from tuners.reporting.plotting import new_axes, save
from wmr_gym.atomic import atomic_write
from wmr_gym.ros.nav2 import NAV2_CONTROLLERS, nav2_texts
from wmr_gym.ros.node_core import NodeParameters
from wmr_gym.runtime.gains_file import GAINS_FORMAT
from wmr_gym.runtime.gains_file import gains_document as runtime_gains_document

__all__ = ["GAINS_FORMAT", "convergence_csv", "gains_document", "ros2_document", "write_outputs"]


def _floats(a) -> list:
    return np.asarray(a, dtype=float).round(12).tolist()


def _run_summary(result, index: int = 0) -> dict:
    return {
        "cost": float(result.cost[index]),
        "rms_position_error_m": float(result.rms_position_error[index]),
        "peak_torque_Nm": float(result.peak_torque[index]),
        "peak_force_N": float(result.peak_force[index]),
        "peak_speed_mps": float(result.peak_speed[index]),
        "diverged": bool(result.diverged[index]),
    }


def gains_document(outcome) -> dict:
    """The content of ``gains.yaml`` (module docstring) of a :class:`tuners.experiments.tune.TuneOutcome`: the
    rebuildable core that :func:`wmr_gym.runtime.load_tracker` reads, then what the tune found."""
    job = outcome.job
    settings = job.settings
    doc = runtime_gains_document(job.problem, outcome.best_params, wheel_inertia=settings["robot"]["wheel_inertia"])
    if outcome.lqr_gain is not None:
        doc["lqr_gain"] = {"state": ["V", "omega", "omega_L", "omega_R"], "K": _floats(outcome.lqr_gain)}
    doc["limits"] = {k: v for k, v in settings["motors"].items() if v is not None}
    doc["path"] = {
        "file": None if job.path_file is None else job.path_file.name,
        "sha256": job.path_sha256,
        "duration_s": float(job.problem.task.duration),
    }
    doc["tuner"] = {"name": job.tuner, "budget": job.budget, "seed": job.seed, "evaluations": outcome.evaluations}
    doc["revision"] = outcome.revision
    doc["result"] = _run_summary(outcome.best_run)
    doc["verdict"] = {"ready": outcome.verdict.ok, "checks": outcome.verdict.lines()}
    return doc


def ros2_document(outcome) -> dict:
    """The node's parameter file: :class:`~wmr_gym.ros.node_core.NodeParameters` naming ``gains.yaml`` beside it
    (the node reads the gains, the period and the reference from there), under ``<node>: ros__parameters:``."""
    return {outcome.job.node: {"ros__parameters": NodeParameters(gains_file="gains.yaml").as_dict()}}


def _nav2(outcome, out: Path, distro: str) -> list[Path]:
    doc = gains_document(outcome)
    if doc["controller"] not in NAV2_CONTROLLERS:
        return []
    texts = nav2_texts(doc, outcome.job.node, distro)
    return [atomic_write(out / f"{outcome.job.node}.{suffix}.yaml", text) for suffix, text in texts.items()]


def _bags(outcome, out: Path) -> tuple[list[Path], str | None]:
    """Each verdict run as a rosbag2 folder under ``bags/``; (the folders, a note when rosbags is missing)."""
    from wmr_gym.ros.bag import write_run

    try:
        import rosbags  # noqa: F401
    except ImportError:
        return [], "bags SKIPPED (install the ros extra: pip install -e '.[ros]')"
    (out / "bags").mkdir(exist_ok=True)
    return [write_run(out / "bags" / name, run.traces) for name, run in outcome.verdict.runs.items()], None


def _dump(doc: dict, path: Path) -> Path:
    return atomic_write(path, yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100))


def _figures(outcome, out: Path) -> list[Path]:
    tr, ref_run = outcome.best_run.traces, outcome.default_run
    t = tr.t
    files = []
    fig, ax = new_axes(figsize=(6, 6))
    ref = tr.reference if tr.reference.ndim == 2 else tr.reference[0]
    ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.2, label="reference")
    ax.plot(tr.pose[0, :, 0], tr.pose[0, :, 1], lw=1.5, label="tuned gains")
    if ref_run is not None and ref_run.traces is not None:
        ax.plot(ref_run.traces.pose[0, :, 0], ref_run.traces.pose[0, :, 1], lw=1.0, alpha=0.7, label="default gains")
    ax.set_aspect("equal", adjustable="datalim")
    files.append(save(fig, ax, out / "tracking.png", xlabel="x (m)", ylabel="y (m)", title="Tracked path"))
    fig, ax = new_axes()
    err = tr.errors[0]
    ax.plot(t, 100 * np.hypot(err[:, 0], err[:, 1]), label="position error (cm)")
    ax.plot(t, np.degrees(err[:, 2]), label="heading error (deg)")
    files.append(save(fig, ax, out / "errors.png", xlabel="t (s)", ylabel="error", title="Tracking errors"))
    fig, ax = new_axes()
    ax.plot(t, tr.torques[0, :, 0], label="tau_L")
    ax.plot(t, tr.torques[0, :, 1], label="tau_R")
    if outcome.job.max_torque is not None:
        for sign in (1, -1):
            ax.axhline(sign * outcome.job.max_torque, color="r", ls=":", lw=1)
    files.append(save(fig, ax, out / "torques.png", xlabel="t (s)", ylabel="N m", title="Wheel torques vs limit"))
    hist = outcome.history
    fig, ax = new_axes()
    ax.semilogy(hist[:, 0], hist[:, 1], label=objective_label(outcome.job))
    files.append(
        save(fig, ax, out / "convergence.png", xlabel="evaluations", ylabel="best tuned cost", title="Convergence")
    )
    return files


def objective_label(job) -> str:
    """What the tuner minimised (the convergence's cost), against the nominal robot's cost the tables report."""
    if job.noisy:
        return "tuned cost: the noisy twin (new noise each evaluation)"
    if job.robust_scenarios:
        return f"tuned cost: the {job.risk} over {job.robust_scenarios} perturbed robots"
    return "tuned cost: the nominal robot"


def _sections(outcome) -> list[str]:
    lines = []
    warnings = (*outcome.job.warnings, *outcome.warnings)
    for title, items in (("Choice", outcome.choice), ("Warnings", warnings), ("Remedies", outcome.remedies)):
        if items:
            lines += [f"## {title}", "", *[f"- {x}" for x in items], ""]
    return lines


def _report_markdown(outcome, bags=(), bag_note=None) -> str:
    doc = gains_document(outcome)
    job = outcome.job
    lines = [
        f"# Tuning report: {job.problem.controller.name} on {doc['path']['file'] or job.problem.task.name}",
        "",
        f"Tuner `{job.tuner}`, {outcome.evaluations} evaluations (budget {job.budget}"
        f"{f', {job.robust_scenarios} robots each' if job.robust_scenarios else ''}), seed {job.seed}, "
        f"{outcome.wall_time:.1f} s. Plant `{doc['plant']['model']}`, motors {doc['limits'] or 'unlimited'}.",
        "",
        f"The cost columns are the nominal robot's; the convergence figure shows the {objective_label(job)}.",
        "",
        *(
            [f"The reference strays at most {100 * job.stray_m:.2f} cm from the given points.", ""]
            if job.stray_m is not None
            else []
        ),
        "| gains | cost (nominal robot) | RMS position error (cm) | peak torque (N m) | diverged |",
        "|---|---:|---:|---:|---|",
    ]
    for label, run in (("tuned", outcome.best_run), ("default", outcome.default_run)):
        if run is None:
            continue
        s = _run_summary(run)
        lines.append(
            f"| {label} | {s['cost']:.4g} | {100 * s['rms_position_error_m']:.3g} | {s['peak_torque_Nm']:.3g} | "
            f"{'yes' if s['diverged'] else 'no'} |"
        )
    lines += ["", "## Verdict", "", "```", *outcome.verdict.lines(), "```", ""]
    lines += _sections(outcome)
    if outcome.diagnosis:
        lines += ["## Feasibility", "", *[f"- {d}" for d in outcome.diagnosis], ""]
    lines += ["## Parameters", "", "| name | value |", "|---|---:|"]
    lines += [f"| {k} | {v:.6g} |" for k, v in doc["parameters"].items()]
    lines += ["", "## Figures", ""]
    for name in ("tracking", "errors", "torques", "convergence"):
        lines.append(f"![{name}]({name}.png)")
    lines += ["", "## Runs as rosbag2", ""]
    if bag_note:
        lines.append(bag_note)
    for bag in bags:
        score = f"wmrtrack score bags/{bag.name} --gains gains.yaml"
        lines.append(f"- `bags/{bag.name}/` (MCAP): the {bag.name} verdict run; `{score}` scores it")
    return "\n".join(lines) + "\n"


def convergence_csv(history: np.ndarray) -> str:
    """The best cost per evaluation as CSV text (``episodes,best_cost``), the costs as plain decimal numbers."""
    return "episodes,best_cost\n" + "".join(f"{int(e)},{float(c)!r}\n" for e, c in np.asarray(history))


def write_outputs(outcome, out: str | Path, *, nav2_distro: str = "jazzy") -> list[Path]:
    """Write every file of the module docstring into the folder ``out`` (created), each one atomically; the
    paths written. ``wmrtrack tune`` writes into a staging folder that it renames into place when all are
    written (:class:`tuners.harness.outdir.OutputFolder`)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [_dump(gains_document(outcome), out / "gains.yaml")]
    files.append(_dump(ros2_document(outcome), out / f"{outcome.job.node}.ros2.yaml"))
    files += _nav2(outcome, out, nav2_distro)
    bags, note = _bags(outcome, out)
    files += bags
    files.append(atomic_write(out / "convergence.csv", convergence_csv(outcome.history)))
    files += _figures(outcome, out)
    files.append(atomic_write(out / "report.md", _report_markdown(outcome, bags, note)))
    return files
