"""The tracker outside the simulator: driven step by step against the simulator's plant, it is the simulated loop.

The oracle is the simulator itself: ``TuningProblem.evaluate(..., record=True)`` records the poses and the applied
torques of the closed loop; the tracker, loaded from a written gains file and called once a period with the plant's
measurements, must give the same poses and torques (to the bit against the numpy loop, to 1e-12 against the
compiled one).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import wmr_gym
from wmr_gym import PathTask, load_tracker, make_problem
from wmr_gym.runtime.gains_file import GAINS_FORMAT, gains_document
from wmr_gym.simulator import plant_step

ROOT = Path(__file__).resolve().parents[1]
ROBOT = {"wheel_radius": 0.08, "track_width": 0.4, "mass": 12.0, "inertia": 0.4, "friction": 0.05}
WHEEL_INERTIA = 0.002
POINTS = [[0, 0], [0.8, 0], [1.4, 0.5], [1.6, 1.2]]
#: A torque limit (N m) at which every runtime controller's motors saturate on this path, none diverging.
SATURATING = 0.3
#: The controllers a robot can run: every tunable one but the NMPC (CasADi; its own test below).
RUNTIME_CONTROLLERS = ("lqr_fopid", "bsc_fopid", "pid_lqr", "kanayama_lqr", "integral_backstepping", "stanley", "rpp")


def _problem(controller: str, plant: str = "physical", torque_limit: float | None = 5.0, points=POINTS, **kw):
    task = PathTask(points, speed=0.3)
    return make_problem(
        task,
        controller=controller,
        robot=ROBOT,
        plant={"model": plant, "model_params": {"wheel_inertia": WHEEL_INERTIA}, "torque_limit": torque_limit},
        **kw,
    )


def _write(tmp_path: Path, problem, params) -> Path:
    f = tmp_path / f"{problem.controller.name}.gains.yaml"
    f.write_text(yaml.safe_dump(gains_document(problem, params, wheel_inertia=WHEEL_INERTIA), sort_keys=False))
    return f


def _drive(trk, problem) -> tuple[np.ndarray, np.ndarray]:
    """The tracker against the problem's own plant: poses (T, 3) and applied torques (T, 2)."""
    n = wmr_gym.simulator.sample_times(problem.task.duration, problem.sim.dt).size
    pose = np.asarray(problem.task.start_pose, dtype=float)[None].copy()
    off = problem.start_offset()
    if off is not None:
        pose = pose + off
    x = np.zeros((1, 4))
    advance = plant_step(problem.robot, problem.plant, problem.sim.dt).start(pose, x)
    trk.reset(pose=pose[0])
    poses, torques = np.zeros((n, 3)), np.zeros((n, 2))
    for k in range(n):
        tau = trk.step(k * problem.sim.dt, pose=pose[0], velocity=x[0, :2], wheel_speeds=x[0, 2:])
        poses[k], torques[k] = pose[0], tau
        pose, x = advance(pose, x, np.concatenate([[0.0, 0.0], tau])[None])
    return poses, torques


@pytest.mark.parametrize("controller", RUNTIME_CONTROLLERS)
@pytest.mark.parametrize("saturated", [True, False], ids=["saturating", "unlimited"])
def test_the_tracker_reproduces_the_simulated_closed_loop(tmp_path, controller, saturated):
    # 0.3 N m: the motors of this 12 kg robot sit at their limit for much of the path
    problem = _problem(controller, torque_limit=SATURATING if saturated else None)
    params = np.asarray(problem.controller.default, dtype=float)
    trk = load_tracker(_write(tmp_path, problem, params))
    poses, torques = _drive(trk, problem)
    for backend, tol in (("numpy", 0.0), ("compiled", 1e-12)):
        sim = make_problem(**{**_kwargs(problem), "backend": backend}).evaluate(params[None], record=True)
        assert not sim.diverged[0]
        tr = sim.traces
        np.testing.assert_allclose(poses, tr.pose[0], rtol=0, atol=tol)
        np.testing.assert_allclose(torques, tr.torques[0], rtol=0, atol=tol)


def _kwargs(problem) -> dict:
    return {
        "task": problem.task,
        "controller": problem.controller,
        "robot": problem.robot,
        "plant": problem.plant,
        "controller_config": problem.controller_config,
        "sim": problem.sim,
        "initial_offset": problem.initial_offset,
    }


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["lqr_fopid", "bsc_fopid", "stanley"])
def test_the_tracker_reproduces_the_closed_loop_on_mujoco(tmp_path, controller):
    pytest.importorskip("mujoco")
    problem = _problem(controller, plant="mujoco", torque_limit=SATURATING)
    params = np.asarray(problem.controller.default, dtype=float)
    poses, torques = _drive(load_tracker(_write(tmp_path, problem, params)), problem)
    tr = problem.evaluate(params[None], record=True).traces
    np.testing.assert_allclose(poses, tr.pose[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(torques, tr.torques[0], rtol=0, atol=1e-12)


def test_the_tracker_follows_a_new_path_as_the_simulator_would(tmp_path):
    problem = _problem("bsc_fopid")
    params = np.asarray(problem.controller.default, dtype=float)
    f = _write(tmp_path, problem, params)
    other = PathTask([[0, 0], [1.0, 0.3], [1.5, 1.5]], speed=0.25)
    trk = load_tracker(f, path=other)
    assert trk.duration == pytest.approx(other.duration)
    moved = make_problem(**{**_kwargs(problem), "task": other, "backend": "numpy"})
    poses, torques = _drive(trk, moved)
    tr = moved.evaluate(params[None], record=True).traces
    np.testing.assert_array_equal(poses, tr.pose[0])
    np.testing.assert_array_equal(torques, tr.torques[0])


def test_the_velocity_level_trackers_expose_their_velocity_command(tmp_path):
    problem = _problem("lqr_fopid")
    trk = load_tracker(_write(tmp_path, problem, problem.controller.default))
    ref = trk.reference(0.5)
    trk.step(0.0, pose=ref[:3] + [0.02, 0.01, 0.0], velocity=(0, 0), wheel_speeds=(0, 0))
    assert trk.velocity_command is not None and trk.velocity_command.shape == (2,)
    assert np.all(np.isfinite(trk.velocity_command))


def test_the_tracker_refuses_bad_measurements_and_time_that_goes_back(tmp_path):
    problem = _problem("lqr_fopid")
    trk = load_tracker(_write(tmp_path, problem, problem.controller.default))
    pose = trk.reference(0.0)[:3]
    good = trk.step(0.0, pose=pose, velocity=(0, 0), wheel_speeds=(0, 0))
    assert good.shape == (2,) and np.all(np.isfinite(good))
    for bad in (
        {"pose": (np.nan, 0, 0)},
        {"pose": (0, 0)},
        {"velocity": (np.inf, 0)},
        {"wheel_speeds": (0, 0, 0)},
    ):
        kw = {"pose": pose, "velocity": (0, 0), "wheel_speeds": (0, 0), **bad}
        with pytest.raises(ValueError, match="must"):
            trk.step(0.02, **kw)
    with pytest.raises(ValueError, match="time went backwards"):
        trk.step(-0.02, pose=pose, velocity=(0, 0), wheel_speeds=(0, 0))
    # a skipped period: the memory advances by one period, the reference is read at t, and it is counted
    assert trk.missed_periods == 0
    u = trk.step(0.06, pose=pose, velocity=(0, 0), wheel_speeds=(0, 0))
    assert trk.missed_periods == 1 and np.all(np.isfinite(u))
    assert np.all(np.abs(u) <= 5.0)


def test_gains_files_of_another_format_or_controller_are_refused(tmp_path):
    problem = _problem("lqr_fopid")
    doc = gains_document(problem, problem.controller.default, wheel_inertia=WHEEL_INERTIA)
    f = tmp_path / "g.yaml"
    f.write_text(yaml.safe_dump({**doc, "format": "wmrtrack-gains/1"}))
    with pytest.raises(ValueError, match="format wmrtrack-gains/1 .* tuning again"):
        load_tracker(f)
    f.write_text(yaml.safe_dump({**doc, "format": "something/3"}))
    with pytest.raises(ValueError, match="format"):
        load_tracker(f)
    f.write_text(yaml.safe_dump({**doc, "controller": "lqr_fopd"}))
    with pytest.raises(ValueError, match="controller 'lqr_fopd' is unknown; valid: .*lqr_fopid"):
        load_tracker(f)
    edited = {**doc, "reference": {**doc["reference"], "speed": 0.31}}
    f.write_text(yaml.safe_dump(edited))
    with pytest.raises(ValueError, match="sha256"):
        load_tracker(f)
    assert doc["format"] == GAINS_FORMAT


@pytest.mark.slow
def test_the_tracker_runs_without_numba_to_the_same_bits(tmp_path):
    problem = _problem("lqr_fopid")
    f = _write(tmp_path, problem, problem.controller.default)
    poses, torques = _drive(load_tracker(f), problem)
    (tmp_path / "numba.py").write_text("raise ImportError('numba blocked for this test')\n")
    script = (
        "import sys, numpy as np\n"
        f"sys.path.insert(0, {str(ROOT / 'tests')!r})\n"
        "import wmr_gym\n"
        "from test_runtime_tracker import _drive, _problem\n"
        "assert not wmr_gym.jit.HAVE_NUMBA\n"
        f"p, t = _drive(wmr_gym.load_tracker({str(f)!r}), _problem('lqr_fopid'))\n"
        f"np.save({str(tmp_path / 'p.npy')!r}, p); np.save({str(tmp_path / 't.npy')!r}, t)\n"
    )
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}", "WMRTRACK_BACKEND": "numpy"}
    run = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    np.testing.assert_array_equal(np.load(tmp_path / "p.npy"), poses)
    np.testing.assert_array_equal(np.load(tmp_path / "t.npy"), torques)


def test_the_worked_example_of_the_docs_runs_as_written():
    text = (ROOT / "docs" / "tune-your-robot.md").read_text()
    section = text.split("## Run the tuned gains on your robot", 1)[1]
    block = section.split("```python\n", 1)[1].split("```", 1)[0]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run([sys.executable, "-c", block], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    worst_cm = float(run.stdout.split("worst position error ")[1].split(" cm")[0])
    assert worst_cm < 5.0 and "missed periods 0" in run.stdout


@pytest.mark.slow
def test_the_mppi_tracker_reproduces_the_numpy_loop(tmp_path):
    # the compiled MPPI step differs from the numpy law in the last bits (a known gap); the tracker runs the numpy law
    problem = _problem("mppi", points=[[0, 0], [0.5, 0], [0.8, 0.3]])
    params = np.asarray(problem.controller.default, dtype=float)
    poses, torques = _drive(load_tracker(_write(tmp_path, problem, params)), problem)
    tr = make_problem(**{**_kwargs(problem), "backend": "numpy"}).evaluate(params[None], record=True).traces
    np.testing.assert_array_equal(poses, tr.pose[0])
    np.testing.assert_array_equal(torques, tr.torques[0])


@pytest.mark.parametrize("plant", ["physical", "mujoco"])
def test_the_tracker_reproduces_the_loop_of_the_two_motor_design(tmp_path, plant):
    if plant == "mujoco":
        pytest.importorskip("mujoco")
    config = wmr_gym.ControllerConfig(lqr_model="no_slip", wheel_inertia=WHEEL_INERTIA, design_period=0.02)
    problem = _problem("lqr_fopid", plant=plant, torque_limit=SATURATING, controller_config=config)
    params = np.asarray(problem.controller.default, dtype=float)
    poses, torques = _drive(load_tracker(_write(tmp_path, problem, params)), problem)
    tr = make_problem(**{**_kwargs(problem), "backend": "numpy"}).evaluate(params[None], record=True).traces
    np.testing.assert_array_equal(poses, tr.pose[0])
    np.testing.assert_array_equal(torques, tr.torques[0])


@pytest.mark.slow
def test_the_nmpc_tracker_reproduces_the_simulated_loop(tmp_path):
    pytest.importorskip("casadi")
    problem = _problem("nmpc", points=[[0, 0], [0.4, 0], [0.7, 0.2]])
    params = np.asarray(problem.controller.default, dtype=float)
    poses, torques = _drive(load_tracker(_write(tmp_path, problem, params)), problem)
    tr = problem.evaluate(params[None], record=True).traces
    np.testing.assert_allclose(poses, tr.pose[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(torques, tr.torques[0], rtol=0, atol=1e-12)
