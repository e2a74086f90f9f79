"""``wmrtrack score``: a recorded run against its gains file's reference, with the simulator's cost."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

pytest.importorskip("rosbags")

from wmr_gym import PathTask, make_problem  # noqa: E402
from wmr_gym.ros.bag import write_run  # noqa: E402
from wmr_gym.runtime.gains_file import gains_document  # noqa: E402
from wmr_gym.runtime.score import Run, read_run, run_start, score_run, score_trace  # noqa: E402

ROBOT = {"wheel_radius": 0.08, "track_width": 0.4, "mass": 12.0, "inertia": 0.4, "friction": 0.05}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A simulated run written as a bag, and its gains file, as ``tune`` writes them."""
    out = tmp_path_factory.mktemp("run")
    task = PathTask([[0, 0], [0.8, 0], [1.4, 0.5], [1.6, 1.2]], speed=0.3)
    problem = make_problem(task, controller="bsc_fopid", robot=ROBOT, plant={"model": "physical", "torque_limit": 5})
    params = np.asarray(problem.controller.default)
    run = problem.evaluate(params[None], record=True)
    (out / "gains.yaml").write_text(yaml.safe_dump(gains_document(problem, params)), encoding="utf-8")
    write_run(out / "bag", run.traces)
    return out, run


def test_the_bag_scores_to_the_simulators_cost_and_rms_error(recorded):
    out, run = recorded
    s = score_run(out / "bag", out / "gains.yaml")
    assert s.start_s == 0.0 and s.coverage == 1.0
    assert s.rms_position_error_m == pytest.approx(run.rms_position_error[0], abs=1e-9)
    assert s.cost == pytest.approx(run.cost[0], abs=1e-9)
    assert s.peak_wheel_effort_Nm == pytest.approx(run.peak_torque[0], abs=1e-9)


def test_a_run_that_starts_late_on_another_clock_is_aligned_on_its_start(recorded):
    out, run = recorded
    rec = read_run(out / "bag")
    lead = np.arange(1, 101) * 0.02  # 2 s at rest before the tracker starts, on a clock at 1000 s
    stamps = np.concatenate([lead, 2.0 + 0.02 + rec.stamps]) + 1000.0
    poses = np.concatenate([np.repeat(rec.poses[:1], 100, axis=0), rec.poses])
    speeds = np.concatenate([np.zeros((100, 2)), rec.speeds])
    start = run_start(Run(stamps, poses, speeds, reference_start=1000.0 + 2.02))
    assert start == pytest.approx(1000.0 + 2.02, abs=1e-9)
    # without the reference's stamps: the last sample at rest, later by the periods it creeps under 1 mm
    creep = run_start(Run(stamps, poses, speeds))
    assert 1000.0 + 2.0 <= creep <= 1000.0 + 2.02 + 10 * 0.02
    problem = make_problem(PathTask([[0, 0], [0.8, 0], [1.4, 0.5], [1.6, 1.2]], speed=0.3), controller="bsc_fopid",
                           robot=ROBOT, plant={"model": "physical", "torque_limit": 5})  # fmt: skip
    from wmr_gym.simulator import reference_samples

    refs = reference_samples(problem.task, 0.02, rec.stamps.size)
    s = score_trace(stamps, poses, refs, 0.02, (1.0, 1.0, 1.0), start=start)
    assert s.rms_position_error_m == pytest.approx(run.rms_position_error[0], abs=1e-9)


def test_a_run_covering_under_90_percent_is_refused_naming_what_it_covers(recorded, tmp_path):
    out, _ = recorded
    rec = read_run(out / "bag")
    keep = rec.stamps.size * 8 // 10
    csv = tmp_path / "short.csv"
    rows = [",".join(map(repr, map(float, (t, *p)))) for t, p in zip(rec.stamps[:keep], rec.poses[:keep], strict=True)]
    csv.write_text("t,x,y,theta\n" + "\n".join(rows) + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"covers 80% of the reference \(7\.3\d s of its 9\.24 s"):
        score_run(csv, out / "gains.yaml", start=0.0)
    with pytest.raises(ValueError, match=r"covers \d\d% of the reference"):
        score_run(csv, out / "gains.yaml")  # aligned on when it starts to move


def test_a_csv_run_scores_its_poses_like_the_bag(recorded, tmp_path):
    out, run = recorded
    rec = read_run(out / "bag")
    csv = tmp_path / "run.csv"
    rows = [",".join(map(repr, map(float, (t, *p)))) for t, p in zip(rec.stamps, rec.poses, strict=True)]
    csv.write_text("t,x,y,theta\n" + "\n".join(rows) + "\n", encoding="utf-8")
    s = score_run(csv, out / "gains.yaml", start=0.0)
    assert s.rms_position_error_m == pytest.approx(run.rms_position_error[0], abs=1e-9)
    assert s.peak_wheel_effort_Nm is None


def test_bad_runs_are_refused_with_the_reason(recorded, tmp_path):
    out, _ = recorded
    with pytest.raises(ValueError, match=r"no topic '/odometry'; the bag has .*/joint_states.*/odom"):
        score_run(out / "bag", out / "gains.yaml", odom_topic="/odometry")
    with pytest.raises(ValueError, match="carries geometry_msgs/msg/PoseStamped, not nav_msgs/msg/Odometry"):
        score_run(out / "bag", out / "gains.yaml", odom_topic="/reference_pose")
    bad = tmp_path / "bad.csv"
    bad.write_text("time,x,y\n0,0,0\n", encoding="utf-8")
    with pytest.raises(ValueError, match="header t,x,y,theta"):
        score_run(bad, out / "gains.yaml")
    still = tmp_path / "still.csv"
    still.write_text("t,x,y,theta\n0,0,0,0\n1,0,0,0\n", encoding="utf-8")
    with pytest.raises(ValueError, match="never moves"):
        score_run(still, out / "gains.yaml")


def test_the_command_prints_one_json_line_with_the_figures(recorded):
    out, run = recorded
    cmd = [sys.executable, "-m", "tuners.commands", "score", str(out / "bag"), "--gains", str(out / "gains.yaml")]
    done = subprocess.run([*cmd, "--json"], capture_output=True, text=True, check=True)
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1
    figures = json.loads(lines[0])
    assert figures["rms_position_error_m"] == pytest.approx(run.rms_position_error[0], abs=1e-9)
    assert figures["cost"] == pytest.approx(run.cost[0], abs=1e-9)
    text = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    assert "RMS position error" in text and "peak wheel effort" in text
    missing = subprocess.run([*cmd[:4], str(out / "nope"), *cmd[5:]], capture_output=True, text=True)
    assert missing.returncode == 2 and "no such run" in missing.stderr


def test_the_reference_reads_back_from_the_bag_at_the_odometrys_stamps(recorded):
    from wmr_gym.ros.bag import read_odometry, read_reference

    out, run = recorded
    t_ref, ref = read_reference(out / "bag")
    t_odom, _ = read_odometry(out / "bag")
    assert np.array_equal(t_ref, t_odom)
    assert np.allclose(ref[:, :2], run.traces.reference[: len(ref), :2], atol=1e-12)
