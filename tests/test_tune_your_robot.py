"""Tune your own robot: paths from points, the problem file, ``python -m tuners.tune`` and its verdict."""

from __future__ import annotations

import copy
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import wmr_gym
from tuners.experiments.tune import diagnose, main
from wmr_gym import load_job, load_problem
from wmr_gym.ros.node_core import NodeParameters
from wmr_gym.runtime.score import score_run
from wmr_gym.runtime.verdict import judge
from wmr_gym.tasks.paths import PathTask, path_split, random_path, read_path_csv
from wmr_gym.tasks.trajectories import ParametricTask

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "robot.yaml"
POINTS = [[0, 0], [1, 0], [2, 1], [2, 2], [1, 3], [0, 2.5]]


# --- paths from points ----------------------------------------------------------------------------------------


def _dense(task, n=20001):
    t = np.linspace(0.0, task.duration, n)
    return t, task.reference(t)


def test_a_path_from_points_starts_and_ends_at_rest_within_its_acceleration():
    task = PathTask(POINTS, speed=0.4, accel=0.3)
    t, ref = _dense(task)
    v = ref[:, 3]
    assert v[0] == 0.0 and v[-1] == pytest.approx(0.0, abs=1e-9)
    assert v.max() == pytest.approx(0.4, rel=1e-9)
    assert np.abs(np.gradient(v, t)).max() <= 0.3 * (1 + 1e-3)
    assert np.trapezoid(v, t) == pytest.approx(task.length, rel=1e-6)


def test_a_path_passes_through_its_points_and_its_heading_and_turn_rate_agree_with_its_motion():
    task = PathTask(POINTS, speed=0.4)
    t, ref = _dense(task)
    d = np.min(
        np.hypot(ref[:, None, 0] - np.array(POINTS)[None, :, 0], ref[:, None, 1] - np.array(POINTS)[None, :, 1]), 0
    )
    assert d.max() < 2e-3  # every point is on the reference (to its sampling)
    xd, yd = np.gradient(ref[:, 0], t), np.gradient(ref[:, 1], t)
    assert np.abs(xd - ref[:, 3] * np.cos(ref[:, 2])).max() < 1e-3
    assert np.abs(yd - ref[:, 3] * np.sin(ref[:, 2])).max() < 1e-3
    assert np.abs(np.gradient(np.unwrap(ref[:, 2]), t) - ref[:, 4])[5:-5].max() < 1e-3


def test_a_timed_path_reaches_its_points_at_their_times():
    pts = np.array([[0, 0, 0], [1, 0, 4], [2, 1, 8], [2, 2, 11]], dtype=float)
    task = PathTask(pts)
    ref = task.reference(pts[:, 2])
    np.testing.assert_allclose(ref[:, :2], pts[:, :2], atol=1e-9)
    assert task.duration == 11.0 and ref[0, 3] == 0.0


def test_a_curve_from_rest_is_finite_and_heads_where_it_accelerates():
    # x = t^2 / 2, y = 0: at rest at t = 0, accelerating along +x (the old ParametricTask divided by v = 0 there)
    def curve(t):
        z = np.zeros_like(t)
        return 0.5 * t * t, z, t, z, np.ones_like(t), z

    task = ParametricTask("from_rest", 2.0, curve)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ref = task.reference(np.linspace(0, 2, 11))
    assert np.isfinite(ref).all() and ref[0, 2] == 0.0 and ref[0, 4] == 0.0
    result = wmr_gym.make_objective(task).evaluate(np.asarray(wmr_gym.PAPER_GAINS)[None])
    assert not result.diverged[0]


def test_a_task_of_no_time_or_a_non_finite_reference_is_refused():
    with pytest.raises(ValueError, match="duration"):
        ParametricTask("none", 0.0, lambda t: (t,) * 6)

    def nan_curve(t):
        x = np.where(t > 1.0, np.nan, t)
        o = np.ones_like(t)
        return x, 0 * t, o, 0 * t, 0 * t, 0 * t

    with pytest.raises(ValueError, match="not finite at t = 1.02"):
        wmr_gym.make_objective(ParametricTask("nan", 3.0, nan_curve))(np.asarray(wmr_gym.PAPER_GAINS)[None])


def test_random_paths_are_seeded_within_their_curvature_and_the_splits_are_disjoint():
    a, b = random_path(7), random_path(7)
    t = np.linspace(0, a.duration, 4001)
    np.testing.assert_array_equal(a.reference(t), b.reference(t))
    assert not np.array_equal(a.reference(t), random_path(8).reference(t))
    ref = a.reference(t)
    moving = ref[:, 3] > 1e-3
    assert np.abs(ref[moving, 4] / ref[moving, 3]).max() <= 2.0
    names = {s: {p.name for p in path_split(s, 3)} for s in ("train", "validation", "test")}
    assert not (names["train"] & names["validation"]) and not (names["validation"] & names["test"])
    with pytest.raises(ValueError, match="unknown split"):
        path_split("dev")


def test_the_env_takes_any_path():
    env = gym.make("WMRTrack-v0", task=random_path(3))
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(env.action_space.sample())
    assert terminated and np.isfinite(reward)


def test_a_csv_error_names_its_line(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("x,y\n0,0\n\n1,0\n2,abc\n")
    with pytest.raises(ValueError, match=r"p.csv:5: not a number"):
        read_path_csv(f)
    f.write_text("x,y,t\n0,0,0\n\n1,0,2\n2,0,1\n")
    with pytest.raises(ValueError, match=r"p.csv:5: times must increase, got t = 1.0"):
        read_path_csv(f)


# --- the problem file -------------------------------------------------------------------------------------------


def test_the_example_file_loads_the_robot_the_motors_and_the_path():
    job = load_job(EXAMPLE)
    p = job.problem
    assert p.robot.mass == 12.0 and p.robot.inertia == 0.4 and p.robot.track_width == 0.4
    assert p.plant.model == "physical" and p.plant.model_params.wheel_inertia == 0.002
    assert p.plant.torque_limit == 5.0 and job.constraints is None
    assert isinstance(p.task, PathTask) and p.task.reference(np.zeros(1))[0, 3] == 0.0
    assert len(job.path_sha256) == 64
    again = load_problem(EXAMPLE)  # the same problem: the same cost, to the bit
    x = np.asarray(p.controller.default)[None]
    assert again.robot == p.robot and again.plant == p.plant
    assert again.evaluate(x).cost[0] == p.evaluate(x).cost[0]


def _write(tmp_path, mutate, files=()):
    data = yaml.safe_load(EXAMPLE.read_text())
    data = copy.deepcopy(data)
    mutate(data)
    (tmp_path / "path.csv").write_text((ROOT / "examples" / "path.csv").read_text())
    for name, text in files:
        (tmp_path / name).write_text(text)
    f = tmp_path / "job.yaml"
    f.write_text(yaml.safe_dump(data))
    return f


def _rename(section, old, new):
    def mutate(d):
        target = d if section is None else d[section]
        target[new] = target.pop(old)

    return mutate


def _set(section, **kv):
    def mutate(d):
        (d if section is None else d.setdefault(section, {})).update(kv)

    return mutate


BAD = [
    ("misspelt key", _rename("robot", "mass", "mas"), (), r"unknown key 'robot.mas'; did you mean 'robot.mass'\?"),
    ("misspelt top key", _rename(None, "controller", "controler"), (), r"did you mean 'controller'\?"),
    ("zero mass", _set("robot", mass=0), (), r"robot.mass: Input should be greater than 0"),
    ("negative radius", _set("robot", wheel_radius=-0.1), (), r"robot.wheel_radius: Input should be greater"),
    ("zero track", _set("robot", track=0.0), (), r"robot.track: Input should be greater than 0"),
    ("missing path file", _set("path", csv="nope.csv"), (), r"nope.csv: cannot read the path file"),
    ("one point", _set("path", csv="one.csv"), (("one.csv", "x,y\n1,1\n1,1\n"),), r"at least two distinct"),
    ("nan in path", _set("path", csv="n.csv"), (("n.csv", "x,y\n0,0\n1,nan\n2,0\n"),), r"n.csv:3: not finite"),
    (
        "inf waypoint",
        lambda d: d.update(path={"waypoints": [[0, 0], [1, float("inf")]], "speed": 0.3}),
        (),
        r"point 2 is not finite",
    ),
    ("times back", _set("path", csv="t.csv"), (("t.csv", "x,y,t\n0,0,0\n1,0,2\n2,0,1\n"),), r"t.csv:4: times must"),
    ("zero duration", lambda d: d.update(path={"waypoints": [[0, 0, 1], [1, 0, 1]]}), (), r"times must increase"),
    ("negative speed", _set("path", speed=-0.4), (), r"path.speed: Input should be greater than or equal to 0.001"),
    ("torque", _set("path", speed=0.4, accel=20.0), (), r"asks .* N m of a wheel .* more than the motors' 5"),
    (
        "wheel speed",
        lambda d: d.update(motors={"max_torque": 5.0, "max_speed": 4.0}),
        (),
        r"motors.max_speed: the path asks 5.99 rad/s of a wheel, more than the motors. 4",
    ),
    ("unknown controller", _set(None, controller="lqr_fopd"), (), r"did you mean 'lqr_fopid'\?"),
    ("unknown plant", _set(None, plant="phisical"), (), r"did you mean 'physical'\?"),
    ("two sources", _set("path", task="s_shape"), (), r"exactly one of csv, waypoints or task"),
]


@pytest.mark.parametrize(("label", "mutate", "files", "message"), BAD, ids=[b[0] for b in BAD])
def test_bad_problem_files_raise_one_line_naming_the_key(tmp_path, label, mutate, files, message):
    f = _write(tmp_path, mutate, files)
    with pytest.raises(ValueError, match=message) as err:
        load_job(f)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(("label", "mutate", "files", "message"), BAD[::4], ids=[b[0] for b in BAD[::4]])
def test_the_command_exits_2_with_the_same_line_and_writes_nothing(tmp_path, capsys, label, mutate, files, message):
    f = _write(tmp_path, mutate, files)
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_:
        main([str(f), "--out", str(out), "--no-progress"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and "Traceback" not in err
    assert not out.exists()


def test_an_unknown_tuner_or_an_empty_out_exits_2(tmp_path, capsys):
    f = _write(tmp_path, _set(None, tuner="cmaes"))
    with pytest.raises(SystemExit) as exit_:
        main([str(f), "--out", str(tmp_path / "o")])
    assert exit_.value.code == 2 and "did you mean 'cma'?" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main([str(EXAMPLE), "--out", ""])
    assert exit_.value.code == 2 and "--out ''" in capsys.readouterr().err


# --- tuning, the gains file and the verdict ----------------------------------------------------------------------


def test_tune_writes_gains_the_robot_stack_reads(tmp_path, capsys):
    f = _write(tmp_path, lambda d: d.update(budget=24, robust={"scenarios": 2}, verdict={"perturbed": 3}))
    out = tmp_path / "out"
    assert main([str(f), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "gains: kp=" in printed and "nominal" in printed and "verdict" in printed
    gains = yaml.safe_load((out / "gains.yaml").read_text())
    spec = wmr_gym.controller_spec("lqr_fopid")
    assert gains["format"] == "wmrtrack-gains/2" and gains["controller"] == "lqr_fopid"
    assert list(gains["parameters"]) == list(spec.param_names)
    assert np.array(gains["lqr_gain"]["K"]).shape == (4, 4)
    assert gains["limits"]["max_torque"] == 5.0 and gains["robot"]["mass"] == 12.0
    assert gains["path"]["sha256"] == load_job(f).path_sha256
    assert gains["tuner"]["evaluations"] <= 24
    ros = yaml.safe_load((out / "wmr_tracker.ros2.yaml").read_text())["wmr_tracker"]["ros__parameters"]
    assert ros == NodeParameters(gains_file="gains.yaml").as_dict()  # the node's file, naming the gains beside it
    assert wmr_gym.load_tracker(out / ros["gains_file"]).dt == gains["dt"]
    # the nominal verdict run as a rosbag2, which scores to the report's figures
    score = score_run(out / "bags" / "nominal", out / "gains.yaml")
    assert score.cost == pytest.approx(gains["result"]["cost"], abs=1e-9)
    assert score.rms_position_error_m == pytest.approx(gains["result"]["rms_position_error_m"], abs=1e-9)
    assert "wmrtrack score bags/nominal --gains gains.yaml" in (out / "report.md").read_text()
    assert not (out / "wmr_tracker.nav2.yaml").exists()  # lqr_fopid has no Nav2 counterpart
    # the stored gains reproduce the stored cost on the file's own problem
    x = np.array(list(gains["parameters"].values()))[None]
    assert load_problem(f).evaluate(x).cost[0] == pytest.approx(gains["result"]["cost"], rel=1e-12)
    for name in ("report.md", "tracking.png", "errors.png", "torques.png", "convergence.png", "convergence.csv"):
        assert (out / name).stat().st_size > 0
    assert "## Verdict" in (out / "report.md").read_text()


def test_the_verdict_fails_gains_that_miss_the_tracking_bar():
    job = load_job(EXAMPLE)
    default = np.asarray(job.problem.controller.default)
    verdict = judge(job, default, mujoco=False)
    assert [c.name for c in verdict.checks] == ["nominal", "perturbed"]
    assert verdict.checks[1].runs == job.verdict.perturbed
    from dataclasses import replace

    strict = replace(job, verdict=replace(job.verdict, max_rms_error=1e-4))
    failed = judge(strict, default, mujoco=False)
    assert not failed.ok and "NOT READY" in failed.lines()[-1] and "FAIL" in failed.lines()[0]


def test_infeasible_motors_get_the_reason_and_measured_remedies(tmp_path):
    # the S-shape starts at speed: the feed-forward asks a start-up jump that 1 N m motors cannot give
    f = _write(
        tmp_path, lambda d: d.update(path={"task": "s_shape"}, motors={"max_torque": 1.0, "handling": "constrain"})
    )
    job = load_job(f)
    assert job.constraints == {"peak_torque": 1.0} and job.problem.plant.torque_limit is None
    x = np.asarray(job.problem.controller.default)
    run = job.problem.evaluate(x[None], record=True)
    lines = diagnose(job, x, run)
    assert run.peak_torque[0] > 1.0
    assert lines[0].startswith("no gains the tuner tried keep the commanded torque within the motors' 1 N m")
    assert "start-up" in lines[1] and "saturate" in lines[2] and "bsc_fopid" in lines[3]


@pytest.mark.slow
def test_the_example_runs_from_the_command_line(tmp_path):
    out = tmp_path / "out"
    run = subprocess.run(
        [sys.executable, "-m", "tuners.tune", str(EXAMPLE), "--out", str(out), "--budget", "40", "--no-progress"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    assert "verdict" in run.stdout and (out / "gains.yaml").exists()


def test_a_hold_at_the_end_lengthens_the_episode_at_rest():
    plain, held = PathTask(POINTS, speed=0.4), PathTask(POINTS, speed=0.4, hold=2.0)
    assert held.duration == pytest.approx(plain.duration + 2.0)
    end = held.reference(np.linspace(plain.duration, held.duration, 5))
    np.testing.assert_allclose(end[:, :3], end[:1, :3].repeat(5, axis=0))
    assert (end[:, 3:] == 0).all()
    with pytest.raises(ValueError, match="hold must be a finite number >= 0"):
        PathTask(POINTS, speed=0.4, hold=-1.0)


@pytest.mark.parametrize("distro, speed", [("jazzy", "desired_linear_vel"), ("rolling", "max_linear_vel")])
def test_tune_of_rpp_nav2_writes_the_nav2_file_of_the_distro_asked_for(tmp_path, distro, speed):
    loose = {"perturbed": 0, "mujoco": False, "max_rms_error": 100.0, "max_saturation": 1.0}
    f = _write(tmp_path, lambda d: d.update(controller="rpp_nav2", budget=6, verdict=loose))
    out = tmp_path / "out"
    assert main([str(f), "--out", str(out), "--no-progress", "--nav2-distro", distro]) == 0
    nav2 = yaml.safe_load((out / "wmr_tracker.nav2.yaml").read_text())
    plugin = nav2["controller_server"]["ros__parameters"]["FollowPath"]
    gains = yaml.safe_load((out / "gains.yaml").read_text())
    assert plugin[speed] == gains["parameters"]["desired_linear_vel"]
    base = (out / "wmr_tracker.base.yaml").read_text()
    assert base.startswith("# Parameters of rpp_nav2 with no Nav2 counterpart") and "kp_v" in base
