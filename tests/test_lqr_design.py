"""The LQR laws designed on the robot they drive: two wheel torques, no slip, sampled at the control period.

Oracles: python-control's ``lqr`` and ``dlqr`` on the same matrices, scipy's exact ZOH sampling, central
differences of the gain and of the closed-loop cost, and eq. 22's design left exactly as it was.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.linalg import expm

from wmr_gym import ControllerConfig, PathTask, RobotParams, load_job, make_objective, make_problem
from wmr_gym.controllers.lqr_tracking import LQRDynamics
from wmr_gym.plants.physical import PhysicalParams, body_matrices

control = pytest.importorskip("control")

ROBOT = RobotParams(wheel_radius=0.08, track_width=0.4, mass=12.0, inertia=0.4, friction=0.05)
SMALL = RobotParams(wheel_radius=0.03, track_width=0.15, mass=1.0, inertia=0.01, friction=0.001)
Q = np.array([[12.0, 9.0, 15.0, 18.0]])
R = np.array([[6.0, 6.0, 3.0, 3.0]])


def _body(robot: RobotParams, iw: float):
    a, g = body_matrices(robot, PhysicalParams(wheel_inertia=iw))
    return np.diag(a), np.array([[g[0], g[0]], [-g[1], g[1]]])


def _folded(robot: RobotParams) -> np.ndarray:
    r, b = robot.wheel_radius, 0.5 * robot.track_width
    wheels = Q[0, 2] + Q[0, 3]
    return np.diag([Q[0, 0] + wheels / r**2, Q[0, 1] + wheels * b * b / r**2])


def test_the_continuous_no_slip_gain_is_python_controls_lqr():
    law = LQRDynamics(Q, R, ROBOT, ControllerConfig(lqr_model="no_slip", wheel_inertia=0.002))
    a, b = _body(ROBOT, 0.002)
    k, _, _ = control.lqr(a, b, _folded(ROBOT), np.diag(R[0, 2:]))
    np.testing.assert_allclose(law.k[0, 2:, :2], k, rtol=1e-9, atol=1e-12)
    assert not law.k[0, :2].any() and not law.k[0, :, 2:].any()  # no force rows, no wheel-speed columns


@pytest.mark.parametrize("robot", [ROBOT, SMALL], ids=["12kg", "1kg"])
def test_the_sampled_no_slip_gain_is_python_controls_dlqr_of_the_exact_zoh_model(robot):
    h, iw = 0.02, 2e-5 if robot is SMALL else 0.002
    law = LQRDynamics(Q, R, robot, ControllerConfig(lqr_model="no_slip", wheel_inertia=iw, design_period=h))
    a, b = _body(robot, iw)
    big = expm(np.block([[a, b], [np.zeros((2, 4))]]) * h)  # the exact ZOH of xdot = A x + B u
    ad, bd = big[:2, :2], big[:2, 2:]
    k, _, _ = control.dlqr(ad, bd, _folded(robot), np.diag(R[0, 2:]))
    np.testing.assert_allclose(law.k[0, 2:, :2], k, rtol=1e-8, atol=1e-10)
    assert np.all(np.abs(np.linalg.eigvals(ad - bd @ law.k[0, 2:, :2])) < 1)  # stable in sample


def test_the_sampled_gains_tangents_are_central_differences():
    config = ControllerConfig(lqr_model="no_slip", wheel_inertia=0.002, design_period=0.02)
    law = LQRDynamics(Q, R, ROBOT, config)
    rng = np.random.default_rng(0)
    dq, dr = rng.normal(size=(1, 3, 4)), rng.normal(size=(1, 3, 4))
    dk = law.gain_tangents(dq, dr)
    eps = 1e-6
    for d in range(3):
        up = LQRDynamics(Q + eps * dq[:, d], R + eps * dr[:, d], ROBOT, config).k.reshape(1, 16)
        down = LQRDynamics(Q - eps * dq[:, d], R - eps * dr[:, d], ROBOT, config).k.reshape(1, 16)
        np.testing.assert_allclose(dk[0, d], (up - down)[0] / (2 * eps), rtol=1e-5, atol=1e-8)


def test_the_exact_gradient_runs_through_the_no_slip_design():
    config = ControllerConfig(lqr_model="no_slip", wheel_inertia=2.5e-4, design_period=0.02)
    objective = make_objective("circle", plant="physical", controller_config=config)
    x = np.array(objective.bounds).mean(axis=1)[None]
    value, grad = objective.value_and_grad(x)
    h = 1e-6 * np.maximum(np.abs(x[0]), 1.0)
    for j in (0, 5, 7, 10):
        e = np.zeros_like(x)
        e[0, j] = h[j]
        fd = (objective(x + e)[0] - objective(x - e)[0]) / (2 * h[j])
        assert grad[0, j] == pytest.approx(fd, rel=1e-4, abs=1e-9)
    assert value[0] == pytest.approx(objective(x)[0])


def test_eq22s_design_is_the_default_and_unchanged():
    law = LQRDynamics(Q, R, ROBOT, ControllerConfig())
    k, _, _ = control.lqr(*law.inverse.matrices, np.diag(Q[0]), np.diag(R[0]))
    np.testing.assert_allclose(law.k[0], k, rtol=1e-9, atol=1e-12)
    assert law.k.shape == (1, 4, 4) and ControllerConfig().lqr_model == "eq22"


def _small_problem(config: ControllerConfig, backend=None):
    task = PathTask([[0, 0], [0.5, 0], [1, 0.25], [1.25, 0.75]], speed=0.15, accel=0.2)
    plant = {"model": "physical", "model_params": {"wheel_inertia": 2e-5}, "torque_limit": 1.0}
    return make_problem(task, robot=SMALL, plant=plant, controller_config=config, backend=backend)


def test_on_a_light_robot_the_sampled_design_tracks_where_eq22_chatters_at_the_limit():
    from wmr_gym.runtime.verdict import saturation

    sampled = ControllerConfig(lqr_model="no_slip", wheel_inertia=2e-5, design_period=0.02)
    runs = {}
    for label, config in (("eq22", ControllerConfig()), ("no_slip", sampled)):
        problem = _small_problem(config)
        runs[label] = problem.evaluate(np.asarray(problem.controller.default)[None], record=True)
    eq22, no_slip = runs["eq22"], runs["no_slip"]
    assert saturation(eq22, 1.0)[0] > 0.5  # eq. 22's design holds the 1 N m motors at their limit
    assert saturation(no_slip, 1.0)[0] < 0.05 and no_slip.rms_position_error[0] < 0.01
    assert np.abs(no_slip.traces.forces).max() == 0.0  # it commands the two motors only
    numpy = _small_problem(sampled, backend="numpy")  # the numpy loop gives the compiled loop's cost
    again = numpy.evaluate(np.asarray(numpy.controller.default)[None])
    assert again.cost[0] == pytest.approx(no_slip.cost[0], rel=1e-12)


def test_the_problem_file_designs_on_the_robot_its_plant_is(tmp_path):
    doc = {
        "robot": {"mass": 1.0, "body_inertia": 0.01, "wheel_radius": 0.03, "track": 0.15, "wheel_inertia": 2e-5},
        "path": {"waypoints": [[0, 0], [0.5, 0], [1, 0.25]], "speed": 0.15},
    }
    configs = {}
    for plant, model in (("physical", None), ("mujoco", None), ("paper", None), ("physical", "eq22")):
        f = tmp_path / f"{plant}-{model}.yaml"
        f.write_text(yaml.safe_dump({**doc, "plant": plant, **({"lqr_model": model} if model else {})}))
        configs[(plant, model)] = load_job(f).problem.controller_config
    for plant in ("physical", "mujoco"):
        c = configs[(plant, None)]
        assert (c.lqr_model, c.wheel_inertia, c.design_period) == ("no_slip", 2e-5, 0.02)
    assert configs[("paper", None)].lqr_model == "eq22" and configs[("physical", "eq22")].lqr_model == "eq22"
