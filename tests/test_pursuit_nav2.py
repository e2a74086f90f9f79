"""Nav2's RPP on the path (``rpp_nav2``): closed forms, Nav2's own rules, and PythonRobotics' pure pursuit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles.python_robotics_pure_pursuit import curvature as pr_curvature

from wmr_gym import controller_spec, make_problem
from wmr_gym.controllers.fopid_velocity import FOPIDVelocityDynamics
from wmr_gym.controllers.pursuit_nav2 import (
    NAV2_RPP_DEFAULT,
    Nav2RPPController,
    Nav2RPPSettings,
    carrot,
    circle_segment_intersection,
    curvature,
)
from wmr_gym.model import RobotParams

DT = 0.02


def _controller(params=NAV2_RPP_DEFAULT, settings=None, path=None, heading=0.0):
    vel = np.asarray(controller_spec("rpp_nav2").default[len(NAV2_RPP_DEFAULT) :])
    p = np.atleast_2d(np.asarray(params, dtype=float))
    ctrl = Nav2RPPController(p, FOPIDVelocityDynamics(np.tile(vel, (p.shape[0], 1)), RobotParams()), settings)
    ctrl.reset(dt=DT, horizon=10.0, pose=np.zeros((p.shape[0], 3)), x=np.zeros((p.shape[0], 4)))
    refs = np.zeros((len(path), 5))
    refs[:, :2], refs[:, 2] = path, heading
    ctrl.preview(refs)
    return ctrl


def _line(y0=0.0, x0=-1.0, x1=5.0, n=601):
    xs = np.linspace(x0, x1, n)
    return np.stack([xs, np.full(n, y0)], axis=1)


@pytest.mark.parametrize("radius, phi", [(0.5, 0.3), (2.0, 1.0), (-1.5, 0.7)])
def test_coulters_curvature_of_a_point_on_a_circle_through_the_robot_is_its_inverse_radius(radius, phi):
    x, y = abs(radius) * math.sin(phi), radius * (1.0 - math.cos(phi))
    assert curvature(np.array([x]), np.array([y]))[0] == pytest.approx(1.0 / radius, rel=1e-12)


def test_the_carrot_guard_gives_zero_curvature_within_a_millimetre_squared():
    assert curvature(np.array([0.02]), np.array([0.02]))[0] == 0.0
    assert curvature(np.array([0.03]), np.array([0.02]))[0] != 0.0


@pytest.mark.parametrize("offset, lookahead", [(0.0, 0.6), (0.2, 0.6), (-0.35, 0.9)])
def test_the_carrot_on_a_line_is_the_point_at_exactly_the_lookahead(offset, lookahead):
    path = _line(offset)
    local, dist = path[None], np.hypot(path[:, 0], path[:, 1])[None]
    valid = (np.arange(len(path)) >= np.argmin(dist[0]))[None]
    c = carrot(local, valid, dist, np.array([lookahead]))[0]
    assert c == pytest.approx([math.sqrt(lookahead**2 - offset**2), offset], abs=1e-12)


def test_the_carrot_on_a_circle_lies_on_the_circle_of_the_lookahead_between_two_samples():
    r, lookahead = 1.0, 0.7
    phi = np.linspace(0.0, np.pi, 200)
    path = np.stack([r * np.sin(phi), r * (1.0 - np.cos(phi))], axis=1)  # through the robot, heading +x
    dist = np.hypot(path[:, 0], path[:, 1])
    c = carrot(path[None], np.ones((1, len(path)), bool), dist[None], np.array([lookahead]))[0]
    assert math.hypot(*c) == pytest.approx(lookahead, abs=1e-12)
    k = int(np.argmax(dist >= lookahead))
    seg = path[k] - path[k - 1]
    t = np.dot(c - path[k - 1], seg) / np.dot(seg, seg)
    assert 0.0 <= t <= 1.0
    chord = 2.0 * r * math.asin(lookahead / (2.0 * r))  # the arc's angle to the exact carrot on the circle
    assert np.allclose(c, [r * math.sin(chord / r), r * (1 - math.cos(chord / r))], atol=1e-4)


def test_circle_segment_intersection_returns_the_point_on_the_segment_at_the_radius():
    rng = np.random.default_rng(3)
    for _ in range(50):
        p1 = rng.uniform(-0.3, 0.3, 2)
        p2 = p1 + rng.uniform(0.5, 1.5) * np.array([math.cos(a := rng.uniform(0, 6.3)), math.sin(a)])
        r = rng.uniform(np.hypot(*p1) + 1e-3, np.hypot(*p2) - 1e-3) if np.hypot(*p2) > np.hypot(*p1) + 2e-3 else None
        if r is None:
            continue
        q = circle_segment_intersection(p1, p2, np.asarray(r))
        assert math.hypot(*q) == pytest.approx(r, abs=1e-12)
        u, w = p2 - p1, q - p1
        assert abs(u[0] * w[1] - u[1] * w[0]) < 1e-12 and 0.0 <= np.dot(q - p1, p2 - p1) <= np.dot(p2 - p1, p2 - p1)


def test_the_carrot_and_curvature_match_python_robotics_where_a_sample_lies_at_the_lookahead():
    """PythonRobotics takes the first sample at least Lf away; Nav2 interpolates to exactly L. With a sample at
    exactly L the two carrots and curvatures coincide."""
    rng = np.random.default_rng(11)
    compared = 0
    for _ in range(40):
        s = np.cumsum(rng.uniform(0.01, 0.05, 120))
        kappa = rng.uniform(-1.5, 1.5)
        path = np.stack([np.sin(kappa * s) / kappa, (1 - np.cos(kappa * s)) / kappa], axis=1)
        pose = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-0.3, 0.3)])
        j = int(rng.integers(20, 60))
        d = np.hypot(*(path - pose[:2]).T)
        if not np.all(d[np.argmin(d) : j] < d[j]):
            continue
        lookahead = float(d[j])
        ctrl = _controller((0.5, 1e-9, lookahead, lookahead, 0.9, 0.25), Nav2RPPSettings(costmap_extent=5.0), path)
        ctrl.cmd_vel(pose[None], np.zeros((1, 2)))  # steps 1-6 once; the carrot's curvature is omega / v
        c, s_ = math.cos(pose[2]), math.sin(pose[2])
        delta = path - pose[:2]
        local = np.stack([c * delta[:, 0] + s_ * delta[:, 1], -s_ * delta[:, 0] + c * delta[:, 1]], axis=1)
        valid = (np.arange(len(path)) >= np.argmin(d))[None]
        ours = curvature(*carrot(local[None], valid, d[None], np.array([lookahead]))[0][:, None])[0]
        theirs, index = pr_curvature(pose[0], pose[1], pose[2], path[:, 0], path[:, 1], lookahead)
        assert index == j
        assert ours == pytest.approx(theirs, rel=1e-9, abs=1e-12)
        compared += 1
    assert compared >= 10


def test_rotate_to_heading_starts_above_its_threshold_with_nav2s_limits():
    st = Nav2RPPSettings()
    for bearing, rotates in (
        (st.rotate_to_heading_min_angle - 0.01, False),
        (st.rotate_to_heading_min_angle + 0.01, True),
    ):
        lookahead = 0.6
        target = lookahead * np.array([math.cos(bearing), math.sin(bearing)])
        path = np.stack([np.linspace(0, target[0], 50), np.linspace(0, target[1], 50)], axis=1)
        path = np.concatenate(
            [path, target + np.outer(np.linspace(0.01, 2, 100), [math.cos(bearing), math.sin(bearing)])]
        )
        ctrl = _controller((0.5, 1e-9, lookahead, lookahead, 0.9, 0.25), path=path)
        v, w = ctrl.cmd_vel(np.zeros((1, 3)), np.array([[0.3, 0.5]]))[0]
        if rotates:
            assert v == 0.0
            assert w == pytest.approx(min(1.8, 0.5 + st.max_angular_accel * DT), abs=1e-12)
        else:
            assert v > 0.0 and w == pytest.approx(v * curvature(*target[:, None])[0], rel=1e-9)


def test_the_speed_on_a_tight_arc_is_scaled_by_r_over_r_min_and_floored_at_the_minimum_speed():
    radius = 0.4
    phi = np.linspace(0.0, np.pi / 2, 400)
    path = np.stack([radius * np.sin(phi), radius * (1 - np.cos(phi))], axis=1)
    for min_speed in (0.0, 0.4):
        ctrl = _controller(
            (0.6, 1e-9, 0.3, 0.3, 0.9, min_speed), Nav2RPPSettings(approach_velocity_scaling_dist=0.0), path
        )
        v, w = ctrl.cmd_vel(np.zeros((1, 3)), np.zeros((1, 2)))[0]
        assert w / v == pytest.approx(1.0 / radius, rel=1e-3)
        assert v == pytest.approx(max(0.6 * (w / v) ** -1 / 0.9, min_speed), rel=1e-3)


def test_the_speed_is_never_negative_nor_above_the_desired_speed_even_ahead_of_the_path():
    path = _line()
    ctrl = _controller(path=path)
    for x0 in np.linspace(-0.5, 4.0, 10):
        v, _ = ctrl.cmd_vel(np.array([[x0, 0.05, 0.1]]), np.array([[0.4, 0.0]]))[0]
        assert 0.0 <= v <= NAV2_RPP_DEFAULT[0]


def test_the_lookahead_scales_with_the_measured_speed_not_the_references():
    path = _line(0.3)
    ctrl = _controller((0.5, 1.5, 0.3, 0.9, 0.9, 0.25), path=path)
    slow = ctrl.cmd_vel(np.zeros((1, 3)), np.array([[0.0, 0.0]]))[0]
    ctrl = _controller((0.5, 1.5, 0.3, 0.9, 0.9, 0.25), path=path)
    fast = ctrl.cmd_vel(np.zeros((1, 3)), np.array([[0.6, 0.0]]))[0]
    # an offset of 0.3 m: at L = 0.9 the carrot's bearing is asin(1/3); at L = 0.3 it is 90 degrees (rotate)
    assert slow[0] == 0.0 and fast[0] > 0.0
    assert fast[1] / fast[0] == pytest.approx(2 * 0.3 / 0.9**2, rel=1e-9)


def test_the_approach_slows_to_the_distance_left_over_the_scaling_distance():
    path = _line(0.0, 0.0, 1.0, 201)
    ctrl = _controller((0.5, 1e-9, 0.3, 0.3, 0.9, 0.25), path=path)
    v, _ = ctrl.cmd_vel(np.array([[0.6, 0.0, 0.0]]), np.zeros((1, 2)))[0]
    assert v == pytest.approx(0.5 * 0.4 / 0.6, rel=1e-9)


def test_rpp_nav2_at_the_circles_speed_tracks_it_within_8_cm():
    problem = make_problem(controller="rpp_nav2", task="circle")
    params = np.asarray(controller_spec("rpp_nav2").default)
    params[0] = 0.15  # the circle's speed
    run = problem.evaluate(params[None])
    assert not run.diverged[0] and run.rms_position_error[0] < 0.08


def test_a_runs_cost_does_not_depend_on_the_batch_it_is_in():
    """The law runs in numpy: a closed loop amplifies a last-bit difference between a batch and a single run into
    percent (a tuner's re-simulation check fails), so every run must compute the same bits alone."""
    spec = controller_spec("rpp_nav2")
    problem = make_problem(controller="rpp_nav2", task="s_shape", plant={"model": "physical", "torque_limit": 5.0})
    lo, hi = np.array(spec.bounds).T
    x = lo + (hi - lo) * np.random.default_rng(0).random((6, len(lo)))
    batch = problem.evaluate(x).cost
    alone = [problem.evaluate(x[i : i + 1]).cost[0] for i in range(len(x))]
    assert batch.tolist() == alone


def test_the_spec_is_one_param_record_per_parameter_and_gives_them_back():
    from wmr_gym.controllers.pursuit_nav2 import NAV2_RPP_PARAMETERS

    spec = controller_spec("rpp_nav2")
    assert spec.params[: len(NAV2_RPP_PARAMETERS)] == NAV2_RPP_PARAMETERS
    assert [p.name for p in spec.params] == list(spec.param_names)
    assert all(p.doc for p in spec.params)  # every parameter says what it is
